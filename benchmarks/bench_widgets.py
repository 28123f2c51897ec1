"""Every update of the lecture widgets, timed: each control swept through its range (issue 17).

A widget update is what a student waits for after moving a slider or ticking a box: the computation
and the new picture (PNG), without the browser's round trip. The budget is 200 ms per update; the
script prints the median and the worst update per control and every update over budget.
Run: ``.venv/bin/python benchmarks/bench_widgets.py`` (a measurement, not a test: the time depends on
the machine and its load).
"""

import time

import numpy as np

from mcsensors.widgets.camera import PARAMS, IntrinsicsApp
from mcsensors.widgets.gps import PseudorangeWidget

BUDGET_MS = 200.0


def _sweep(update, controls, compute_ms):
    """``{control: ([ms per update], [ms of computation])}`` for ``update(name=value)`` over each control's values.

    ``compute_ms(state)`` reads the widget's own timing of its computation (without drawing).
    """
    out = {}
    for name, values in controls.items():
        ts, cs = [], []
        for v in values:
            t0 = time.perf_counter()
            st = update(**{name: v})
            ts.append(1e3 * (time.perf_counter() - t0))
            cs.append(compute_ms(st))
        out[name] = (ts, cs)
    return out


def _report(title, times):
    print(f"\n{title}: budget {BUDGET_MS:.0f} ms of computation per update")
    print(f"{'control':24s} {'updates':>8s} {'compute median':>15s} {'compute max':>12s} {'with PNG max':>13s}")
    worst = 0.0
    for name, (ts, cs) in times.items():
        worst = max(worst, max(cs))
        print(f"{name:24s} {len(ts):8d} {np.median(cs):12.1f} ms {max(cs):9.1f} ms {max(ts):10.1f} ms"
              + ("   OVER BUDGET" if max(cs) > BUDGET_MS else ""))
    print(f"worst computation: {worst:.1f} ms ({'within' if worst <= BUDGET_MS else 'OVER'} the budget)")
    return worst


def main():
    w = PseudorangeWidget()
    c = w.controls
    gps = {k: np.linspace(s.min, s.max, 8).astype(type(s.value)).tolist()
           for k, s in c.items() if hasattr(s, "min")}
    gps.update({k: [not c[k].value, c[k].value] * 3 for k, s in c.items() if not hasattr(s, "min")})
    w.update()  # the first draw builds the figure
    worst = _report("GPS pseudorange widget (lecture 07)", _sweep(w.update, gps, lambda st: st["compute_ms"]))

    app = IntrinsicsApp()
    cam = {k: np.linspace(*app._ranges[k], 8).tolist() for k in PARAMS}
    worst = max(worst, _report("camera intrinsics widget (lecture 08)",
                               _sweep(app.update, cam, lambda st: 1e3 * st["compute_s"])))
    print(f"\nall widgets: worst computation {worst:.1f} ms against a budget of {BUDGET_MS:.0f} ms")


if __name__ == "__main__":
    main()
