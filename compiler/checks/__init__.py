"""The checker: small lint rules in families (one module each), registered in `registry.py`.

`check(plan_file)` runs every rule and returns all diagnostics, sorted by position. Importing a
family registers its rules; this package imports them all, so `check` sees every rule.
"""

from __future__ import annotations

from . import geometry, names, parts, planning, tasknames, values
from .registry import check

#: the rule families (importing one registers its rules; `registry.RULES` keeps their order)
FAMILIES = (geometry, names, parts, planning, tasknames, values)

__all__ = ["FAMILIES", "check"]
