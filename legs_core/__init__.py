"""LEGS-POMDP: language- and gesture-guided object search under partial observability."""

__version__ = "0.1.0"
