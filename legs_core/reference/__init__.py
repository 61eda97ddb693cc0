"""Reference implementations that our planners are checked against (the `bench` extra).

`pomdp_py_legs` writes the LEGS-POMDP as pomdp_py models, so that pomdp_py's POUCT plans on
exactly the domain our compiled PO-UCT simulates. pomdp_py is optional: import the module through
`load_pomdp_py_legs`, which says how to install it when it is missing.
"""

from __future__ import annotations

from types import ModuleType

INSTALL_HINT = "pip install -e '.[bench]' (pomdp-py==1.3.5.1)"


class ReferenceMissing(RuntimeError):
    """A reference planner was asked for but its package is not installed."""


def load_pomdp_py_legs() -> ModuleType:
    """The `pomdp_py_legs` module, or ReferenceMissing naming the extra to install."""
    try:
        from . import pomdp_py_legs
    except ModuleNotFoundError as exc:
        if exc.name is None or not exc.name.startswith("pomdp_py"):
            raise
        raise ReferenceMissing(f"the pomdp_py reference needs pomdp_py: {INSTALL_HINT}") from exc
    return pomdp_py_legs


def pomdp_py_available() -> bool:
    """True when pomdp_py can be imported here."""
    try:
        load_pomdp_py_legs()
    except ReferenceMissing:
        return False
    return True
