"""Robot failures injected into the closed loop (`twin run --fail ROBOT@SECONDS`; beyond the paper)."""
from __future__ import annotations


def parse_failures(texts) -> list[tuple[str, float]]:
    """`ROBOT@T` (sim seconds) -> [(robot, T)]; ValueError with the offending text."""
    out = []
    for text in texts or []:
        name, sep, t = text.partition("@")
        try:
            if not sep or not name:
                raise ValueError
            out.append((name, float(t)))
        except ValueError:
            raise ValueError(f"--fail {text!r}: expected ROBOT@SECONDS, e.g. aerial_0@30") from None
    return out


class Faults:
    """The failures still to come, in time order. `inject(t, trajs)` fails each robot whose time has come: it
    stops where it is (its trajectory is dropped from `trajs`), its sensor goes dark, and `on_failure(name)`
    tells the loop (which takes it out of the layout)."""

    def __init__(self, failures, robots, *, events: list, log, on_failure):
        self.pending = sorted(failures, key=lambda f: f[1])
        self.by_name = {r.name: r for r in robots}
        unknown = {name for name, _ in self.pending} - set(self.by_name)
        if unknown:
            raise ValueError(f"--fail {sorted(unknown)[0]}: no such robot (fleet: {', '.join(sorted(self.by_name))})")
        self.events, self.log, self.on_failure = events, log, on_failure

    def inject(self, t: float, trajs: dict) -> None:
        while self.pending and self.pending[0][1] <= t:
            name, _ = self.pending.pop(0)
            r = self.by_name[name]
            if r.alive:
                r.alive = False
                trajs.pop(name, None)
                self.on_failure(name)
                self.events.append({"t": round(t, 2), "event": "failure", "robot": name})
                self.log(f"  t={t:.1f} s: {name} failed; the others re-optimise")
