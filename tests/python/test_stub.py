"""The type stub is the module's reference: everything it declares exists at run time, and
everything the module exports is declared."""

import ast
from pathlib import Path

import tessera

STUB = Path(tessera.__file__).with_name("__init__.pyi")


def declared() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text())
    names: set[str] = set()
    members: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        if isinstance(node, ast.ClassDef):
            members[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else n.target.id  # type: ignore[union-attr]
                for n in node.body
                if isinstance(n, ast.FunctionDef) or (isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name))
            }
    return names, members


def test_the_stub_ships_with_the_package() -> None:
    assert STUB.is_file() and STUB.with_name("py.typed").is_file()


def test_every_declared_name_exists() -> None:
    names, members = declared()
    helpers = {"Progress"}  # type aliases of the stub only
    for name in names - helpers:
        assert hasattr(tessera, name), name
    for cls, attrs in members.items():
        runtime = getattr(tessera, cls)
        # Exception attributes are set on instances; everything else is on the class.
        if issubclass(runtime, BaseException):
            continue
        for attr in attrs - {"__init__"}:
            assert hasattr(runtime, attr), f"{cls}.{attr}"


def test_every_export_is_declared() -> None:
    names, _ = declared()
    assert set(tessera.__all__) <= names | {"__version__"}
