"""python/eyelens/_core.pyi describes the extension as built: the same public names in the module
and in every class, and the same parameter names as the bindings' signatures."""
import ast
import inspect
import re
from pathlib import Path

import pytest

import eyelens
from eyelens import _core

STUB = Path(eyelens.__file__).with_name("_core.pyi")


def _public(names):
    return {n for n in names if not n.startswith("_")}


def _stub():
    tree = ast.parse(STUB.read_text())
    return {node.name: node for node in tree.body if isinstance(node, (ast.ClassDef, ast.FunctionDef))}, tree


def _members(cls: ast.ClassDef) -> dict:
    """Members of a stub class, with those of its bases that the stub defines (the private _Enum)."""
    defs, _ = _stub()
    out = {}
    for base in cls.bases:
        if isinstance(base, ast.Name) and base.id in defs:
            out.update(_members(defs[base.id]))
    for node in cls.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


def _runtime_members(cls) -> set:
    return _public(cls.__dict__)


def test_the_stub_ships_with_the_package():
    assert STUB.is_file() and STUB.with_name("py.typed").is_file()


def test_module_names_match():
    defs, tree = _stub()
    assigned = {t.id for node in tree.body if isinstance(node, ast.Assign) for t in node.targets
                if isinstance(t, ast.Name)}
    stub_names = _public(defs) | _public(assigned)
    assert stub_names == _public(dir(_core))


@pytest.mark.parametrize("name", sorted(n for n in _public(dir(_core)) if inspect.isclass(getattr(_core, n))))
def test_class_members_match(name):
    defs, _ = _stub()
    assert isinstance(defs[name], ast.ClassDef)
    assert _public(_members(defs[name])) == _runtime_members(getattr(_core, name))


def _signature_names(doc: str, name: str) -> list:
    """Parameter names of the first line of a pybind11 docstring, "name(a: T, *, b: U = 1) -> R"."""
    line = doc.splitlines()[0]
    assert line.startswith(name + "("), line
    body, depth, params, cur = line[len(name) + 1:], 0, [], ""
    for ch in body:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            if depth == 0:
                break
            depth -= 1
        if ch == "," and depth == 0:
            params.append(cur)
            cur = ""
        else:
            cur += ch
    params.append(cur)
    return [re.split(r"[:=]", p)[0].strip() for p in params if p.strip()]


def _stub_names(fn: ast.FunctionDef) -> list:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args]
    if a.kwonlyargs:
        names += ["*"] + [x.arg for x in a.kwonlyargs]
    return names


def _callables():
    for n in sorted(_public(dir(_core))):
        obj = getattr(_core, n)
        if inspect.isclass(obj):
            for m, v in obj.__dict__.items():
                f = v.__func__ if isinstance(v, staticmethod) else v
                if (m == "__init__" or not m.startswith("_")) and callable(f) and (getattr(f, "__doc__", "") or "").startswith(m + "("):
                    yield n, m, f
        elif callable(obj) and not isinstance(obj, type):
            yield None, n, obj


@pytest.mark.parametrize("owner, name, fn", [pytest.param(*c, id=f"{c[0]}.{c[1]}" if c[0] else c[1]) for c in _callables()])
def test_parameter_names_match(owner, name, fn):
    defs, _ = _stub()
    node = _members(defs[owner])[name] if owner else defs[name]
    assert _stub_names(node) == _signature_names(fn.__doc__, name)
