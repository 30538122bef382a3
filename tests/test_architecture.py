"""docs/architecture.md quotes the import-linter contract CI checks: the quote and pyproject.toml are one."""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _quoted_contract() -> dict:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    blocks = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if b.startswith("[tool.importlinter]")]
    assert len(blocks) == 1, "docs/architecture.md must quote the [tool.importlinter] section once"
    return tomllib.loads(blocks[0])["tool"]["importlinter"]


def test_the_documented_contract_is_the_one_ci_checks():
    checked = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    assert _quoted_contract() == checked


def test_the_documented_order_lists_the_contracts_layers_in_their_order():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    order = re.search(r"## The order\n.*?```\n(.*?)```", text, re.S).group(1)
    listed = [line.split()[1] for line in order.splitlines() if line.strip()]
    layers = [layer.split()[0] for layer in _quoted_contract()["contracts"][0]["layers"]]
    assert listed == layers
