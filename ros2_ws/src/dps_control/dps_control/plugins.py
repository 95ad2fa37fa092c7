"""Control laws by name: a registered one, an installed plugin, or a ``module:Class`` path.

``law_class(spec)`` returns the controller class of ``spec``: a name of LAWS
(dps_control.laws), the name of an entry point of the group ``dps.controllers`` (a plugin
package installed in the environment; its value ``module:Class``), or ``package.module:Class``
(a module on the Python path). An unknown name, a module that does not import, a missing
class or a class without the interface is a ValueError of one line naming it. The class
builds as ``cls(vessel, dt, batch, gains)`` with its settings dataclass ``cls.gains_class``
(the interface: docs/plugins.md; the built-ins: dps_control.controllers).
``law_names()`` lists the registered laws and the installed plugins.
"""
import importlib
from importlib.metadata import entry_points

from dps_control.laws import LAWS

__all__ = ["ENTRY_POINT_GROUP", "law_class", "gains_class", "law_names", "plugin_laws"]

#: the entry point group a plugin package declares its laws in (name = module:Class)
ENTRY_POINT_GROUP = "dps.controllers"
#: what the loop and the nodes call on a law object (docs/plugins.md)
INTERFACE = ("update", "set_gains", "use_applied_force", "applied")


def plugin_laws():
    """Return {name: "module:Class"} of the installed ``dps.controllers`` entry points."""
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def law_names():
    """Return the registered laws and the installed plugins' names (registered first)."""
    return (*LAWS, *(n for n in plugin_laws() if n not in LAWS))


def _expected():
    return ", ".join(law_names()) + " (or module:Class)"


def law_class(spec):
    """Return the controller class of ``spec`` (a name, a plugin name or ``module:Class``)."""
    if not isinstance(spec, str):
        raise ValueError(f"unknown controller {spec!r}; expected one of {_expected()}")
    target = LAWS.get(spec)
    if target is None and ":" not in spec:
        target = plugin_laws().get(spec)
        if target is None:
            raise ValueError(f"unknown controller {spec!r}; expected one of {_expected()}")
    module, _, name = (target or spec).partition(":")
    try:
        # the registry names each class by path, so that laws.py stays plain data
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"controller {spec!r}: cannot load {module}:{name} "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    except Exception as exc:  # noqa: BLE001 - a plugin's own import error, named in one line
        raise ValueError(f"controller {spec!r}: importing {module} failed "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    missing = [a for a in ("gains_class", *INTERFACE) if not hasattr(cls, a)]
    if not isinstance(cls, type) or missing:
        raise ValueError(f"controller {spec!r}: {module}:{name} is not a controller class "
                         f"(missing {', '.join(missing) or 'a class'}; see docs/plugins.md)")
    return cls


def gains_class(spec):
    """Return the settings dataclass of the gains of law ``spec``."""
    return law_class(spec).gains_class
