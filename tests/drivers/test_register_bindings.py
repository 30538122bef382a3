"""A misspelt register, field or value name in a driver or a twin fails when its module is imported.

The drivers and twins bind every map name they use at the top of the module (``_USER_CTRL =
regs.MAP.USER_CTRL``, ``_FIFO_ENABLE_AND_RESET = _USER_CTRL.compose(FIFO_EN=1, FIFO_RST=1)``), so
their methods name none (tests/drivers/test_register_names.py holds them to that). Here every such
name in every module is misspelt in turn, in a copy of the source, and the copy must fail to import
naming the misspelt name; the unmodified copy imports.
"""

import ast
import importlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from drivers.registers import Frame, Register, RegisterMap, Words
from tests.drivers.test_register_names import attribute_chain

ROOT = Path(__file__).resolve().parents[2]
MODULES = ["drivers/mpu9250.py", "drivers/ak8963.py", "drivers/tcs34725.py", "drivers/tca9548a.py",
           "drivers/emulated/mpu9250.py", "drivers/emulated/ak8963.py", "drivers/emulated/tcs34725.py",
           "drivers/emulated/tca9548a.py"]


def _holder(namespace: dict, chain: list[str]) -> object:
    """What the chain's last name is looked up on (None when the chain leaves the module's names)."""
    obj = namespace.get(chain[0])
    for name in chain[1:-1]:
        obj = getattr(obj, name, None)
    return obj


def map_names(path: str) -> list[tuple[int, int, str]]:
    """Every map name the module's top level looks up: (line, column, name), the column where the name starts.

    A name is a map name when it is looked up on a register map or a register (an attribute or a
    ``compose`` keyword); ``.address`` and the like are Python attributes, not names in the map.
    """
    namespace = vars(importlib.import_module(path.removesuffix(".py").replace("/", ".")))
    found = []
    for statement in ast.parse((ROOT / path).read_text()).body:
        for node in ast.walk(statement):
            chain = attribute_chain(node) if isinstance(node, ast.Attribute) else None
            if chain and _is_map_name(_holder(namespace, chain), chain[-1]):
                found.append((node.end_lineno, node.end_col_offset - len(chain[-1]), chain[-1]))
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "compose":
                found += [(k.lineno, k.col_offset, k.arg) for k in node.keywords]
    return found


def _is_map_name(holder: object, name: str) -> bool:
    if isinstance(holder, RegisterMap):
        return isinstance(getattr(holder, name, None), (Register, Words, Frame))
    return isinstance(holder, Register) and any(f.name == name for f in holder.fields)


def misspelt(source: str, line: int, column: int, name: str) -> tuple[str, str]:
    """``source`` with ``name`` at (line, column) given one letter too many, and the misspelling."""
    lines = source.splitlines(keepends=True)
    text = lines[line - 1]
    assert text[column:column + len(name)] == name, (line, column, name)
    typo = name + "X"
    lines[line - 1] = text[:column] + typo + text[column + len(name):]
    return "".join(lines), typo


def import_copy(source: str, where: Path, name: str) -> None:
    """Import ``source`` as module ``name`` from a file in ``where`` (the copy's own imports are the project's)."""
    path = where / f"{name}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # as an import does: a dataclass looks its module up there
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.modules[name]


@pytest.mark.parametrize("path", MODULES)
def test_every_map_name_a_module_uses_is_checked_when_it_is_imported(path, tmp_path):
    source = (ROOT / path).read_text()
    import_copy(source, tmp_path, "unmodified_copy")  # the copy as it is imports
    names = map_names(path)
    assert names, f"{path} looks up no map name at the top"  # not a vacuous sweep
    for i, (line, column, name) in enumerate(names):
        broken, typo = misspelt(source, line, column, name)
        with pytest.raises(AttributeError, match=typo):
            import_copy(broken, tmp_path, f"copy_{i}")


def test_a_typo_on_the_overflow_path_fails_the_import_of_the_driver(tmp_path):
    """The brief's example, in a fresh interpreter: the field only a FIFO overflow reads, misspelt."""
    source = (ROOT / "drivers/mpu9250.py").read_text()
    assert source.count("_INT_STATUS.FIFO_OFLOW_INT") == 1
    (tmp_path / "good_mpu9250.py").write_text(source)
    (tmp_path / "bad_mpu9250.py").write_text(source.replace("_INT_STATUS.FIFO_OFLOW_INT",
                                                            "_INT_STATUS.FIFO_OVERFLOW_INT"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}

    def run(module: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True,
                              env=env, cwd=tmp_path, timeout=60)

    assert run("good_mpu9250").returncode == 0
    bad = run("bad_mpu9250")
    assert bad.returncode != 0
    assert "AttributeError: register INT_STATUS has no field 'FIFO_OVERFLOW_INT' (did you mean FIFO_OFLOW_INT?)" \
        in bad.stderr
