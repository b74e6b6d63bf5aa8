"""The type stubs (fleetcredit/_core.pyi, shipped with py.typed) name what the extension
exports: every public function and class, and every public method and property of each class."""

import ast
from pathlib import Path

import fleetcredit
import fleetcredit._core as core


def _stubs():
    path = Path(fleetcredit.__file__).with_name("_core.pyi")
    assert path.with_name("py.typed").exists(), "py.typed is not in the installed package"
    tree = ast.parse(path.read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {
        n.name: {m.name for m in n.body if isinstance(m, ast.FunctionDef) and not m.name.startswith("_")}
        for n in tree.body
        if isinstance(n, ast.ClassDef)
    }
    return functions, classes


def test_the_stubs_name_every_export_and_no_other():
    functions, classes = _stubs()
    exported = {n for n in dir(core) if not n.startswith("_")}
    assert functions | set(classes) == exported
    for name, members in classes.items():
        cls = getattr(core, name)
        assert members == {m for m in dir(cls) if not m.startswith("_")}, name
