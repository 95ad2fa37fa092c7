"""The changeover entry of a run with a redundant controller pair (metrics.json; pure numpy).

``changeover_metrics(t, eta, held, events)`` scores the selector's events (the recorded
selector/status messages, or the in-memory pair's: dicts with step, time_s, event, reason,
online, standby, subject, held_steps) against the trajectory:

- ``time_s``, ``step``, ``from``, ``to``, ``reason``, ``held_steps``: the first changeover
  (None without one); ``held_steps``: states the plant ran on the old controller's last tau
  (0 in lockstep);
- ``max_deviation_m``: the largest horizontal distance from the held position (or the
  reference at each state) from the changeover to ``window_s`` after it;
  ``max_deviation_before_m``: the same over the ``window_s`` before it, for comparison (a
  bumpless changeover shows no more than the usual fluctuation);
- ``count`` and ``all`` (every changeover: time_s, from, to, reason, held_steps),
  ``standby_at_end`` (the standby the last event names, "" for none).
"""
import numpy as np

__all__ = ["WINDOW_S", "changeover_metrics", "changeover_markdown", "events_from_messages"]

#: the windows after and before a changeover over which the deviation is taken (s)
WINDOW_S = 60.0


def _max(dist, mask):
    values = dist[mask]
    values = values[np.isfinite(values)]
    return float(np.max(values)) if values.size else None


def events_from_messages(stamped):
    """Selector events (dicts) from read_bag's [(log_time, SelectorStatus message)] list."""
    out = []
    for _, m in stamped:
        out.append({"step": int(m.step), "event": str(m.event), "reason": str(m.reason),
                    "time_s": m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                    "online": str(m.online), "standby": str(m.standby),
                    "subject": str(m.subject), "held_steps": int(m.held_steps)})
    return out


def changeover_metrics(t, eta, held, events, window_s=WINDOW_S):
    """metrics.json ``changeover`` (see the module docstring); t (N,) s, eta (N, 3) m, rad.

    ``held``: (3,) the held pose, or (N, 3) the reference at each state.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    held = np.asarray(held, dtype=float)
    changes = [e for e in events if e["event"] == "changeover"]
    out = {"count": len(changes), "window_s": float(window_s),
           "all": [{"time_s": float(e["time_s"]), "from": e["subject"], "to": e["online"],
                    "reason": e["reason"], "held_steps": int(e["held_steps"])}
                   for e in changes],
           "standby_at_end": events[-1]["standby"] if events else "",
           "time_s": None, "step": None, "from": None, "to": None, "reason": None,
           "held_steps": None, "max_deviation_m": None, "max_deviation_before_m": None}
    if not changes:
        return out
    first = changes[0]
    t0 = float(first["time_s"])
    dist = np.hypot(eta[:, 0] - held[..., 0], eta[:, 1] - held[..., 1])
    out.update(time_s=t0, step=int(first["step"]), reason=first["reason"],
               held_steps=int(first["held_steps"]),
               max_deviation_m=_max(dist, (t >= t0) & (t <= t0 + window_s)),
               max_deviation_before_m=_max(dist, (t >= t0 - window_s) & (t < t0)))
    out["from"], out["to"] = first["subject"], first["online"]
    return out


def changeover_markdown(c):
    """Markdown lines of a ``changeover`` entry (metrics.md)."""
    def num(v, fmt):
        return "-" if v is None else format(v, fmt)
    rows = ["| redundant pair | value |", "|---|---|"]
    if c["time_s"] is None:
        rows.append("| changeover | none |")
    else:
        rows += [f"| changeover | {c['from']} -> {c['to']} at t = {c['time_s']:g} s "
                 f"({c['reason']}) |",
                 f"| steps held on the last tau | {c['held_steps']} |",
                 f"| max deviation {c['window_s']:g} s after / before | "
                 f"{num(c['max_deviation_m'], '.3f')} m / "
                 f"{num(c['max_deviation_before_m'], '.3f')} m |"]
    rows += [f"| changeovers | {c['count']} |",
             f"| standby at the end | {c['standby_at_end'] or 'none'} |"]
    return "\n".join(rows)
