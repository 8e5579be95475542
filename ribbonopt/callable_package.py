"""``ro.simulate(...)`` and ``ro.identify(...)`` whether or not the packages of the same
name are imported.

Importing ``ribbonopt.simulate`` (as the simulator itself does) binds the package to the
attribute ``ribbonopt.simulate``, shadowing the API function of that name. Rather than
rename either, these two packages are made callable: calling the package calls the API
function. ``ribbonopt.api`` is looked up when called, by name, so that the layers below it
do not import it.
"""

from __future__ import annotations

import importlib
import sys
import types

__all__ = ["make_callable"]


class _CallablePackage(types.ModuleType):
    _api_name = ""

    def __call__(self, *args, **kwargs):
        return getattr(importlib.import_module("ribbonopt.api"), self._api_name)(*args, **kwargs)


def make_callable(module_name: str, api_name: str) -> None:
    module = sys.modules[module_name]
    cls = type(f"CallablePackage_{api_name}", (_CallablePackage,), {"_api_name": api_name})
    module.__class__ = cls
