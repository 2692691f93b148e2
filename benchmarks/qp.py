"""Control refinement benchmark: FormationQp (casadi.conic, built once) against the paper's
formulation run as its authors did (CasADi Opti + ipopt, rebuilt every step).

FormationQp is timed with its default rows (clf="split", the controller's) against the
targets, and with the paper's rows (clf="paper"), whose commands are compared with ipopt's:
the two solve the same QP. All solve the same recorded sequences of states:
  * fig3  - a closed-loop run of the paper's Fig. 3 scenario (r = 3, disc obstacle,
            vertical -> triangle, T_ud = 4 s), recorded with FormationQp;
  * grid-r - synthetic closed-loop runs for r = 10, 20, 50: a square block (0.4 m spacing)
            moving 1 m while stretching to 0.55 m x 0.3 m spacing, inside a free box.
Per-step wall time of `FormationQp.solve` (everything the caller pays: Python wrapper,
casadi Function, solver, validity check) and of `solve_paper_ipopt` (build + solve) is
reported as median / p95 / max; the commands of the two are compared where both succeed.
Also compares the conic solvers and the `pairs="local"` option, and (issue 25):
  * swarm scale - grid-r for r = 25, 49, 100 with the per-robot QPs (the default from
            PER_ROBOT_FROM robots) against the central QP (pairs="local"), median / p99
            against 10 ms at r = 100;
  * controller step - `SwarmController.step` on the paper case (r = 3): validation, the
            reached check, the QP and the bookkeeping, median against 25 us.

    python benchmarks/qp.py            # about 2 minutes on 2 cores
    python benchmarks/qp.py --quick    # about 20 seconds
"""

import argparse
import gc
import json
import math
import platform
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.baselines.paper_ipopt import solve_paper_ipopt  # noqa: E402
from swarmspec.controller.params import QP_SOLVERS, QpParams  # noqa: E402
from swarmspec.controller.qp import (  # noqa: E402
    FormationQp,
    disc_obstacle,
    reached,
)

RESULTS = ROOT / "benchmarks" / "results" / "qp.json"
DT = 0.01
SPEED = 5.0
TARGETS_US = {3: 100.0, 10: 500.0, 20: 2000.0}
SCALE_P99_US = {100: 10_000.0}
STEP_MEDIAN_US = 25.0
SPEEDUP_TARGET = 30.0
AGREEMENT = 1e-3  # max |u - u_ipopt| <= AGREEMENT * u_max

VERTICAL = np.array([[0.0, -0.35], [0.0, 0.0], [0.0, 0.35]])
TRIANGLE = np.array([[-0.3, -0.3 / math.sqrt(3)], [0.3, -0.3 / math.sqrt(3)],
                     [0.0, 0.6 / math.sqrt(3)]])


class Scenario:
    """A recorded closed-loop run: the states and the fixed QP inputs."""

    def __init__(self, name: str, params: QpParams, states: list[np.ndarray],
                 waypoint: np.ndarray, offsets: np.ndarray, box: tuple | None,
                 ellipses: list) -> None:
        self.name, self.params, self.states = name, params, states
        self.waypoint, self.offsets, self.box, self.ellipses = waypoint, offsets, box, ellipses


def qp_params(robots: int, **kw: object) -> QpParams:
    # the central QP unless asked: the rows compared with ipopt solve the same QP as ipopt
    base: dict = dict(robots=robots, max_speed=SPEED, separation=0.2, radius=0.05,
                      settle_time=4.0, decomposition="central")
    base.update(kw)
    return QpParams(**base)


def record(name: str, params: QpParams, x0: np.ndarray, waypoint: np.ndarray,
           offsets: np.ndarray, steps: int, box: tuple | None = None,
           ellipses: list | None = None) -> Scenario:
    qp = FormationQp(params)
    x = np.array(x0, dtype=float)
    states = []
    for _ in range(steps):
        states.append(x.copy())
        if reached(x, waypoint, offsets, params.goal_tolerance, params.formation_tolerance):
            break
        x = x + DT * qp.solve(x, waypoint, offsets, box, ellipses=ellipses).u
    return Scenario(name, params, states, waypoint, offsets, box, ellipses or [])


def fig3(steps: int) -> Scenario:
    params = qp_params(3, ellipses=1)
    obstacle = disc_obstacle((1.2, 1.7), 0.5, params.radius)
    return record("fig3", params, VERTICAL, np.array([3.0, 3.0]), TRIANGLE, steps,
                  ellipses=[obstacle])


def block(robots: int, sx: float, sy: float) -> np.ndarray:
    k = math.ceil(math.sqrt(robots))
    o = np.array([(i % k, i // k) for i in range(robots)], dtype=float) * (sx, sy)
    return o - o.mean(axis=0)


def grid(robots: int, steps: int, **kw: object) -> Scenario:
    rng = np.random.default_rng(robots)
    x0 = block(robots, 0.4, 0.4) + rng.normal(0.0, 0.02, (robots, 2))
    half = 0.4 * math.ceil(math.sqrt(robots))
    box = (-half - 0.5, -half - 0.5, half + 1.5, half + 1.0)
    return record(f"grid-{robots}", qp_params(robots, **kw), x0, np.array([1.0, 0.5]),
                  block(robots, 0.55, 0.3), steps, box=box)


def time_formation_qp(sc: Scenario, params: QpParams, states: list[np.ndarray]
                      ) -> tuple[np.ndarray, list, int, FormationQp]:
    qp = FormationQp(params)
    qp.solve(states[0], sc.waypoint, sc.offsets, sc.box, ellipses=sc.ellipses)  # warm-up
    qp = FormationQp(params)
    times, results = [], []
    gc.disable()
    try:
        for x in states:
            t0 = time.perf_counter()
            res = qp.solve(x, sc.waypoint, sc.offsets, sc.box, ellipses=sc.ellipses)
            times.append(time.perf_counter() - t0)
            results.append(res)
    finally:
        gc.enable()
    return np.array(times) * 1e6, results, qp.failures, qp


def time_ipopt(sc: Scenario, states: list[np.ndarray]) -> tuple[np.ndarray, list]:
    solve_paper_ipopt(sc.params, states[0], sc.waypoint, sc.offsets, sc.box,
                      ellipses=sc.ellipses)  # load the plugin
    times, results = [], []
    for x in states:
        t0 = time.perf_counter()
        results.append(solve_paper_ipopt(sc.params, x, sc.waypoint, sc.offsets, sc.box,
                                         ellipses=sc.ellipses))
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e6, results


def summary(times: np.ndarray) -> dict:
    return {"median_us": float(np.median(times)), "p95_us": float(np.percentile(times, 95)),
            "max_us": float(np.max(times)), "samples": int(times.size)}


def subsample(states: list[np.ndarray], count: int) -> list[np.ndarray]:
    if len(states) <= count:
        return states
    idx = np.linspace(0, len(states) - 1, count).round().astype(int)
    return [states[i] for i in idx]


def scale_rows(quick: bool) -> list[dict]:
    """Per-robot against central QP on the same recorded states, r = 25, 49, 100."""
    out = []
    for r in (25, 49, 100):
        sc = grid(r, 60 if quick else 200, decomposition="per_robot")
        row: dict = {"robots": r, "states": len(sc.states)}
        for name, kw in (("per_robot", {"decomposition": "per_robot"}),
                         ("central_local", {"decomposition": "central", "pairs": "local"})):
            p = QpParams(**{**sc.params.__dict__, **kw})
            t0 = time.perf_counter()
            times, _, fails, qp = time_formation_qp(sc, p, sc.states)
            row[name] = {**summary(times), "p99_us": float(np.percentile(times, 99)),
                         "failures": fails, "rows": qp.constraint_count,
                         "build_and_run_s": time.perf_counter() - t0}
        out.append(row)
        print(f"  scale r={r}: {len(sc.states)} states", flush=True)
    return out


def step_row(quick: bool) -> dict:
    """SwarmController.step on the paper case (battery true), replayed in closed loop."""
    from swarmspec.codegen import render as codegen
    from swarmspec.frontend import load
    from swarmspec.simulation.simulate import import_file
    from swarmspec.synthesis import synthesize

    mission = load(ROOT / "specs" / "paper_case.swarm").mission
    assert mission is not None
    strategy = synthesize(mission).strategy
    assert strategy is not None
    out = Path("/tmp") / "swarmspec_bench_step_ctl.py"
    out.write_text(codegen.render_module(mission, strategy, module_name="bench_step_ctl",
                                         source_file="paper_case.swarm"), "utf-8")
    module = import_file(out)
    times = []
    for _ in range(2 if quick else 6):
        ctl = module.Controller()
        x, inputs = ctl.start_positions(), {"battery": True}
        ctl.reset(x, inputs)
        gc.disable()
        try:
            for _ in range(1500):
                t0 = time.perf_counter()
                u = ctl.step(x, inputs)
                times.append(time.perf_counter() - t0)
                x = x + DT * u
        finally:
            gc.enable()
    t = np.array(times) * 1e6
    return {"scenario": "paper_case step", **summary(t), "p99_us": float(np.percentile(t, 99))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="short run")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    quick = args.quick
    grid_steps = 60 if quick else 200
    ipopt_counts = {3: 60 if quick else 400, 10: 8 if quick else 30, 20: 3 if quick else 10,
                    50: 1 if quick else 3}
    solver_sizes = (3, 10) if quick else (3, 10, 20)

    scenarios = {3: fig3(600)}
    for r in (10, 20, 50):
        scenarios[r] = grid(r, grid_steps)

    rows: list[dict] = []
    failures = []
    for r, sc in scenarios.items():
        p = sc.params
        times, results, fails, qp = time_formation_qp(sc, p, sc.states)
        row = {"scenario": sc.name, "robots": r, "states": len(sc.states),
               "constraints": qp.constraint_count, "solver": p.solver, "pairs": p.pairs,
               "clf": p.clf, "formation_qp": {**summary(times), "failures": fails}}
        paper = QpParams(**{**p.__dict__, "clf": "paper"})
        paper_times, paper_results, paper_fails, _ = time_formation_qp(sc, paper, sc.states)
        row["paper_rows"] = {**summary(paper_times), "failures": paper_fails}
        sub = subsample(sc.states, ipopt_counts[r])
        ip_times, ip_results = time_ipopt(sc, sub)
        index = {id(s): k for k, s in enumerate(sc.states)}
        diffs = []
        for x, (u_ip, _, _, ok_ip) in zip(sub, ip_results, strict=True):
            res = paper_results[index[id(x)]]
            if res.ok and not res.fallback and ok_ip:
                diffs.append(float(np.max(np.abs(res.u - u_ip))))
        ip_fail = sum(1 for *_, ok in ip_results if not ok)
        row["ipopt"] = {**summary(ip_times), "failures": ip_fail}
        row["agreement"] = {"compared": len(diffs),
                            "max_abs_du": max(diffs) if diffs else math.nan,
                            "limit": AGREEMENT * SPEED,
                            "ok": bool(diffs) and max(diffs) <= AGREEMENT * SPEED}
        row["speedup_median"] = row["ipopt"]["median_us"] / row["paper_rows"]["median_us"]
        if r >= 10:
            lp = QpParams(**{**p.__dict__, "pairs": "local"})
            lt, _, lf, lqp = time_formation_qp(sc, lp, sc.states)
            row["local"] = {**summary(lt), "failures": lf, "constraints": lqp.constraint_count}
        rows.append(row)
        print(f"  {sc.name}: {len(sc.states)} states", flush=True)

    scale = scale_rows(quick)
    step = step_row(quick)

    solver_rows = []
    for r in solver_sizes:
        sc = scenarios[r]
        for s in QP_SOLVERS:
            sp = QpParams(**{**sc.params.__dict__, "solver": s})
            st, sres, sf, _ = time_formation_qp(sc, sp, sc.states)
            solver_rows.append({"robots": r, "solver": s, **summary(st), "failures": sf})

    print()
    print("Per-step time (us) on recorded closed-loop states; QP = the default (split) rows, "
          "paper = the paper's rows, ipopt = paper baseline (Opti rebuilt + ipopt); speedup "
          "and max|du| compare paper with ipopt")
    hdr = (f"{'scenario':9} {'r':>3} {'rows':>5} {'QP median':>10} {'p95':>8} {'max':>8} "
           f"{'paper med':>10} {'ipopt med':>10} {'p95':>8} {'speedup':>8} {'max|du|':>9} "
           f"{'local med':>10}")
    print(hdr)
    for row in rows:
        q, ip, pr = row["formation_qp"], row["ipopt"], row["paper_rows"]
        loc = row.get("local", {}).get("median_us", math.nan)
        print(f"{row['scenario']:9} {row['robots']:>3} {row['constraints']:>5} "
              f"{q['median_us']:>10.1f} {q['p95_us']:>8.1f} {q['max_us']:>8.1f} "
              f"{pr['median_us']:>10.1f} "
              f"{ip['median_us']:>10.0f} {ip['p95_us']:>8.0f} {row['speedup_median']:>7.0f}x "
              f"{row['agreement']['max_abs_du']:>9.1e} {loc:>10.1f}")
    print()
    print(f"{'r':>3} {'solver':8} {'median':>9} {'p95':>9} {'max':>9} {'failures':>8}")
    for s in solver_rows:
        print(f"{s['robots']:>3} {s['solver']:8} {s['median_us']:>9.1f} {s['p95_us']:>9.1f} "
              f"{s['max_us']:>9.1f} {s['failures']:>8}")

    print()
    print("Swarm scale (us per QP step on grid-r): per-robot QPs against the central QP "
          "(pairs=\"local\")")
    print(f"{'r':>3} {'per-robot med':>14} {'p99':>8} {'max':>8} {'central med':>12} "
          f"{'p99':>8} {'max':>8} {'fails':>6}")
    for row in scale:
        a, b = row["per_robot"], row["central_local"]
        print(f"{row['robots']:>3} {a['median_us']:>14.0f} {a['p99_us']:>8.0f} "
              f"{a['max_us']:>8.0f} {b['median_us']:>12.0f} {b['p99_us']:>8.0f} "
              f"{b['max_us']:>8.0f} {a['failures']:>3}/{b['failures']}")
    print(f"\ncontroller step (paper case, r = 3): median {step['median_us']:.1f} us, "
          f"p99 {step['p99_us']:.1f} us, {step['samples']} steps")

    checks = []
    for row in scale:
        if row["robots"] in SCALE_P99_US:
            p99 = row["per_robot"]["p99_us"]
            checks.append((f"r={row['robots']} per-robot p99 {p99:.0f} us <= "
                           f"{SCALE_P99_US[row['robots']]:.0f} us",
                           p99 <= SCALE_P99_US[row["robots"]]))
        checks.append((f"grid-{row['robots']} no per-robot stops",
                       row["per_robot"]["failures"] == 0))
    checks.append((f"controller step median {step['median_us']:.1f} us <= "
                   f"{STEP_MEDIAN_US:.0f} us", step["median_us"] <= STEP_MEDIAN_US))
    for row in rows:
        r, med = row["robots"], row["formation_qp"]["median_us"]
        if r in TARGETS_US:
            checks.append((f"r={r} median {med:.0f} us <= {TARGETS_US[r]:.0f} us",
                           med <= TARGETS_US[r]))
        if r == 3:
            checks.append((f"r=3 speedup {row['speedup_median']:.0f}x >= {SPEEDUP_TARGET:.0f}x",
                           row["speedup_median"] >= SPEEDUP_TARGET))
        checks.append((f"{row['scenario']} agreement max|du| "
                       f"{row['agreement']['max_abs_du']:.1e} <= {AGREEMENT * SPEED:.0e}",
                       row["agreement"]["ok"]))
        checks.append((f"{row['scenario']} no FormationQp stops",
                       row["formation_qp"]["failures"] == 0))
    print()
    for text, ok in checks:
        print(("PASS " if ok else "FAIL ") + text)
        if not ok:
            failures.append(text)

    document = {
        "benchmark": "refinement QP",
        "quick": quick,
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version(), "casadi": ca.__version__},
        "dt": DT, "max_speed": SPEED,
        "rows": rows, "solvers": solver_rows, "scale": scale, "controller_step": step,
        "checks": [{"check": t, "ok": ok} for t, ok in checks],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(document, indent=2) + "\n")
    print(f"\nwrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
