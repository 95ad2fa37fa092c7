"""Control laws by name: a registered one (dps_control.laws) or a ``module:Class`` path.

``law_class(spec)`` returns the controller class of ``spec`` (a name of LAWS, or
``package.module:Class``); an unknown name, a module that does not import or a missing
class is a ValueError of one line naming it. The class builds as ``cls(vessel, dt, batch,
gains)`` with its settings dataclass ``cls.gains_class`` (dps_control.controllers).
"""
import importlib

from dps_control.laws import LAWS

__all__ = ["law_class", "gains_class"]


def law_class(spec):
    """Return the controller class of ``spec`` (a registered name or ``module:Class``)."""
    if not isinstance(spec, str):
        raise ValueError(f"unknown controller {spec!r}; expected one of {', '.join(LAWS)}")
    target = LAWS.get(spec)
    if target is None and ":" not in spec:
        raise ValueError(f"unknown controller {spec!r}; expected one of {', '.join(LAWS)} "
                         "(or module:Class)")
    module, _, name = (target or spec).partition(":")
    try:
        # the registry names each class by path, so that laws.py stays plain data
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"controller {spec!r}: cannot load {module}:{name} "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    return cls


def gains_class(spec):
    """Return the settings dataclass of the gains of law ``spec``."""
    return law_class(spec).gains_class
