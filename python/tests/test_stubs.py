"""The type stubs describe the compiled module as it is (names, members,
keyword arguments), and the installed package is marked typed."""

import ast
import inspect
import pathlib

import springid
import springid._native as native

STUB = pathlib.Path(springid.__file__).with_name("_native.pyi")


def stub_tree():
    return ast.parse(STUB.read_text())


def test_package_ships_stubs_and_py_typed():
    assert STUB.is_file()
    assert STUB.with_name("py.typed").is_file()


def test_every_public_name_has_a_stub_and_back():
    tree = stub_tree()
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    runtime = {n for n in dir(native) if not n.startswith("_")}
    assert stubbed == runtime


def test_class_members_match():
    for node in stub_tree().body:
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(native, node.name)
        stubbed = {m.name for m in node.body if isinstance(m, ast.FunctionDef) and not m.name.startswith("__")}
        runtime = {m for m in dir(cls) if not m.startswith("__")}
        assert stubbed == runtime, node.name


def test_function_signatures_match():
    for node in stub_tree().body:
        if not isinstance(node, ast.FunctionDef):
            continue
        sig = inspect.signature(getattr(native, node.name))
        args = node.args
        stub_params = [a.arg for a in args.posonlyargs + args.args] + [a.arg for a in args.kwonlyargs]
        assert stub_params == list(sig.parameters), node.name
        kwonly = [p for p, v in sig.parameters.items() if v.kind is inspect.Parameter.KEYWORD_ONLY]
        assert [a.arg for a in args.kwonlyargs] == kwonly, node.name
