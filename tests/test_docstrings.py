"""Every public function and class is documented, and every public argument is described.

In the spirit of python-control's ``docstrings_test.py``: a public callable needs a docstring;
if it takes arguments beyond one obvious input, its numpydoc ``Parameters`` section must name
each of them.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import workbench

SKIP_MODULES = {"workbench.__main__", "workbench.data.__main__"}


def _modules():
    for info in pkgutil.walk_packages(workbench.__path__, "workbench."):
        if info.name not in SKIP_MODULES and not any(
            part.startswith("_") for part in info.name.split(".")[1:]
        ):
            yield importlib.import_module(info.name)


def _public_callables():
    for mod in _modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                yield f"{mod.__name__}.{name}", obj
                for mname, meth in vars(obj).items():
                    if not mname.startswith("_") and inspect.isfunction(meth):
                        yield f"{mod.__name__}.{name}.{mname}", meth


CALLABLES = sorted(_public_callables(), key=lambda t: t[0])


@pytest.mark.parametrize("qualname,obj", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_public_callable_is_documented(qualname, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{qualname} has no docstring"
    if inspect.isclass(obj):
        return
    params = [
        p
        for p in inspect.signature(obj).parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    if len(params) <= 1 and "Parameters" not in doc:
        return  # a one-argument helper described in its summary line
    assert "Parameters" in doc, (
        f"{qualname} takes {[p.name for p in params]} but has no Parameters section"
    )
    section = doc.split("Parameters", 1)[1]
    for p in params:
        assert p.name in section, f"{qualname}: argument {p.name!r} is not documented"
