"""Every name a driver or a twin looks up in a register module exists, and none is looked up at run time.

The drivers and twins bind the registers, fields and values they use at the top of the module
(``_USER_CTRL = regs.MAP.USER_CTRL``), so a misspelt one fails the import (test_register_bindings.py
shows it); what their methods still look up, ``regs.FIFO_DEPTH_BYTES``, ``_SAMPLE.length``, would fail
only when its line runs, and a line on a rare path (a link fault, an overflow) may not run in any
test. So the sources are read, not run: each attribute chain that starts at a register module or at
a module-level name bound to one of its objects is resolved against the real objects, each
``.compose(NAME=...)`` keyword must be a field, and no function may look a name up in a map or a
register (that belongs in the bindings at the top).
"""

import ast
import importlib
from pathlib import Path

import pytest

from drivers.registers import Frame, Register, RegisterMap, Words

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ["drivers/mpu9250.py", "drivers/ak8963.py", "drivers/tcs34725.py", "drivers/tca9548a.py",
           "drivers/emulated/mpu9250.py", "drivers/emulated/ak8963.py", "drivers/emulated/tcs34725.py",
           "drivers/emulated/tca9548a.py", "drivers/emulated/register_device.py"]


def attribute_chain(node: ast.AST) -> list[str] | None:
    """``a.b.c`` as ["a", "b", "c"]; None when the chain does not start at a plain name."""
    names = []
    while isinstance(node, ast.Attribute):
        names.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(names)]


def _imports(tree: ast.Module) -> dict[str, object]:
    """The names a module binds to ``drivers`` modules and their contents by import."""
    roots: dict[str, object] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("drivers"):
            for alias in node.names:
                found = getattr(importlib.import_module(node.module), alias.name, None)
                if found is None:
                    found = importlib.import_module(f"{node.module}.{alias.name}")
                roots[alias.asname or alias.name] = found
    return roots


def _resolve(obj: object, names: list[str]) -> object:
    for name in names:
        obj = getattr(obj, name)
    return obj


def _bind(scope: ast.AST, known: dict[str, object]) -> dict[str, object]:
    """``known`` plus the names ``scope`` assigns to a chain of known ones (``m = regs.MAP``, ``a, b = M.A, M.B``)."""
    bound = dict(known)
    nodes = ast.walk(scope) if not isinstance(scope, ast.Module) else iter(scope.body)
    for node in sorted((n for n in nodes if isinstance(n, ast.Assign)), key=lambda n: n.lineno):
        target, value = node.targets[0], node.value
        same_shape = isinstance(target, ast.Tuple) and isinstance(value, ast.Tuple) and len(target.elts) == len(
            value.elts)
        for t, v in zip(target.elts, value.elts, strict=True) if same_shape else [(target, value)]:
            if not isinstance(t, ast.Name):
                continue
            chain = attribute_chain(v)
            bound.pop(t.id, None)  # rebound: whatever it was, it is not that any more
            if chain and chain[0] in bound:
                try:
                    bound[t.id] = _resolve(bound[chain[0]], chain[1:])
                except AttributeError:
                    pass  # reported where the chain itself is checked
    return bound


def _check(scope: ast.AST, bound: dict[str, object]) -> set[str]:
    problems = set()
    inner = {id(n.value) for n in ast.walk(scope) if isinstance(n, ast.Attribute)}  # checked with their whole chain
    for node in ast.walk(scope):
        chain = attribute_chain(node) if isinstance(node, ast.Attribute) and id(node) not in inner else None
        if chain and chain[0] in bound:
            try:
                _resolve(bound[chain[0]], chain[1:])
            except AttributeError as exc:
                problems.add(f"line {node.lineno}: {'.'.join(chain)} ({exc})")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "compose":
            chain = attribute_chain(node.func.value)
            if chain and chain[0] in bound:
                try:
                    register = _resolve(bound[chain[0]], chain[1:])
                    for keyword in node.keywords:
                        register.field(keyword.arg)
                except AttributeError as exc:
                    problems.add(f"line {node.lineno}: {'.'.join(chain)}.compose ({exc})")
    return problems


def unknown_names(source: str) -> list[str]:
    """What ``source`` names that its register modules and maps do not hold, as "line N: a.b.c (why)"."""
    tree = ast.parse(source)
    module = _bind(tree, _imports(tree))
    problems = _check(tree, module)
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            problems |= _check(node, _bind(node, module))
    return sorted(problems)


def _names_in_a_map(chain: list[str], obj: object) -> list[str]:
    """The names in ``chain`` looked up in a register map or a register, ``obj`` being the chain's first."""
    found = []
    for name in chain[1:]:
        in_map = isinstance(obj, RegisterMap) and isinstance(getattr(obj, name, None), (Register, Words, Frame))
        if in_map or (isinstance(obj, Register) and any(f.name == name for f in obj.fields)):
            found.append(name)
        obj = getattr(obj, name, None)
    return found


def run_time_map_names(source: str) -> list[str]:
    """The map names ``source``'s functions look up when they run, as "line N: a.b.c"; they belong at the top."""
    tree = ast.parse(source)
    module = _bind(tree, _imports(tree))
    problems = set()
    for function in (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))):
        bound = _bind(function, module)
        inner = {id(n.value) for n in ast.walk(function) if isinstance(n, ast.Attribute)}
        for node in ast.walk(function):
            chain = attribute_chain(node) if isinstance(node, ast.Attribute) and id(node) not in inner else None
            if chain and chain[0] in bound and _names_in_a_map(chain, bound[chain[0]]):
                problems.add(f"line {node.lineno}: {'.'.join(chain)}")
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "compose" \
                    and node.keywords:
                problems.add(f"line {node.lineno}: compose({', '.join(k.arg or '**' for k in node.keywords)})")
    return sorted(problems)


@pytest.mark.parametrize("path", SOURCES)
def test_every_register_name_in_a_driver_or_twin_exists(path):
    assert unknown_names((ROOT / path).read_text()) == []


@pytest.mark.parametrize("path", SOURCES)
def test_no_driver_or_twin_looks_a_register_name_up_at_run_time(path):
    assert run_time_map_names((ROOT / path).read_text()) == []


def test_the_run_time_check_finds_every_kind_of_lookup():
    source = ("from drivers import mpu9250_registers as regs\n"
              "_USER_CTRL = regs.MAP.USER_CTRL\n"
              "_SAMPLE = regs.MAP.SAMPLE\n"
              "_RESET = _USER_CTRL.compose(FIFO_RST=1)\n"
              "def method(value):\n"
              "    m = regs.MAP\n"
              "    return (regs.MAP.PWR_MGMT_1, _USER_CTRL.FIFO_EN.decode(value), m.INT_STATUS.address,\n"
              "            _USER_CTRL.compose(FIFO_EN=value), _RESET, _SAMPLE.length, _USER_CTRL.address,\n"
              "            regs.FIFO_DEPTH_BYTES)\n")
    assert run_time_map_names(source) == ["line 7: _USER_CTRL.FIFO_EN.decode", "line 7: m.INT_STATUS.address",
                                          "line 7: regs.MAP.PWR_MGMT_1", "line 8: compose(FIFO_EN)"]


@pytest.mark.parametrize("typo, expected", [
    ("regs.MAP.PWR_MGMT_1.HRESET", "has no field 'HRESET'"),
    ("regs.MAP.PWR_MGNT_1.address", "has no register or value 'PWR_MGNT_1'"),
    ("regs.MAP.FIFO_COUNT.adress", "has no attribute 'adress'"),
    ("regs.FIFO_DEPTH", "has no attribute 'FIFO_DEPTH'"),
    ("M.SAMPLE.lenght", "has no attribute 'lenght'"),
    ("regs.MAP.CONFIG.compose(DLPF=1)", "has no field 'DLPF'"),
    ("M.GYRO_CONFIG.compose(FCHOICE_B=0, GYRO_FS=1)", "has no field 'GYRO_FS'"),
])
def test_the_check_finds_a_typo_on_a_path_that_never_runs(typo, expected):
    source = ("from drivers import mpu9250_registers as regs\n"
              "M = regs.MAP\n"
              "def rarely():\n"
              f"    return {typo}\n")
    found = unknown_names(source)
    assert len(found) == 1 and found[0].startswith("line 4: ") and expected in found[0]


def test_the_check_follows_names_bound_inside_a_function():
    source = ("from drivers import mpu9250_registers as regs\n"
              "def rarely(value):\n"
              "    status, count = regs.MAP.INT_STATUS, regs.MAP.FIFO_COUNT\n"
              "    m = regs.MAP\n"
              "    return status.FIFO_OFLOW.decode(value), count.lenght, m.USER_CTRL.compose(FIFO=1)\n"
              "def elsewhere(m):\n"
              "    return m.anything\n")
    found = unknown_names(source)
    assert [f.split(" (")[0] for f in found] == ["line 5: count.lenght", "line 5: m.USER_CTRL.compose",
                                                  "line 5: status.FIFO_OFLOW.decode"]


def test_the_check_accepts_what_the_map_holds():
    source = ("from drivers import ak8963_registers as regs\n"
              "from drivers.registers import BYTE_MASK\n"
              "M = regs.MAP\n"
              "def f(bus):\n"
              "    return M.CNTL1.compose(MODE=regs.MODE_SINGLE, BIT=1), regs.MAP.H.addresses.stop, BYTE_MASK\n")
    assert unknown_names(source) == []
