"""The fitting benchmark: accuracy against the KCR bound, and speed against OpenCV.

Rerun with::

    python scripts/bench_fit.py            # full run (a few minutes)
    python scripts/bench_fit.py --quick    # smoke run (seconds)
    python scripts/bench_fit.py --only speed --busy --out scripts/results/bench_fit_busy.md
    python scripts/bench_fit.py --only speed --one-thread --out scripts/results/bench_fit_threads.md
    python scripts/bench_fit.py --only geometric --out scripts/results/bench_fit_geometric.md
    python scripts/bench_fit.py --only geometric --cpu-time --out scripts/results/bench_fit_geometric_cpu.md
    python scripts/bench_fit.py --only many --busy --out /tmp/many.md   # just the batch part

It writes a markdown report (default ``scripts/results/bench_fit.md``) and
prints it. Every speed figure is a ratio against the named peer measured in
the same run, on the same points. It runs in the environment as it is (numpy's
BLAS with its default threads, as users have it); ``--one-thread`` sets one
BLAS and OpenCV thread instead, and ``--busy`` keeps a CPU-bound process running
beside the measurements. The speed part ends with the targets, met or missed.

Accuracy: 100 points evenly spaced in t along an arc of the ellipse with
centre (0, 0), semi-axes (100, 50) and angle 0, isotropic Gaussian noise of
standard deviation sigma; for each parameter p of (cx, cy, a, b) the RMS error
over the trials divided by the KCR bound's standard deviation of p
(``visionfit.kcr_bound``). 1.0 is the physical limit for unbiased estimators.
A trial in which a method returns no ellipse (a hyperbola, an unbounded fit,
an error) counts as a failure and is left out of that method's RMS; the
failures are listed.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

if __name__ == "__main__" and "--one-thread" in sys.argv:
    # set before numpy loads its BLAS
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from skimage.measure import EllipseModel  # noqa: E402
import timing  # noqa: E402
from timing import interleaved_medians  # noqa: E402

import visionfit  # noqa: E402
from visionfit import Ellipse, FitError

TRUTH = Ellipse((0.0, 0.0), (100.0, 50.0), 0.0)
N_POINTS = 100
REGIMES = [
    ("full arc, sigma 1.0", 2 * math.pi, 1.0),
    ("half arc, sigma 0.5", math.pi, 0.5),
    ("quarter arc, sigma 0.1", math.pi / 2, 0.1),
    ("quarter arc, sigma 0.5", math.pi / 2, 0.5),
]


def _cv2(fn):
    return lambda pts: Ellipse.from_opencv(fn(pts.astype(np.float32)))


def _skimage(pts):
    model = EllipseModel.from_estimate(pts) if hasattr(EllipseModel, "from_estimate") else None
    if model is None:
        model = EllipseModel()
        if not model.estimate(pts):
            return None
    return Ellipse.from_skimage(model) if model else None


def _visionfit(method):
    def run(pts):
        r = visionfit.fit(pts, method)
        return r.ellipse
    return run


def fitters() -> dict:
    out = {m: _visionfit(m) for m in visionfit.METHODS}
    out.update({
        "cv2.fitEllipse": _cv2(cv2.fitEllipse),
        "cv2.fitEllipseDirect": _cv2(cv2.fitEllipseDirect),
        "cv2.fitEllipseAMS": _cv2(cv2.fitEllipseAMS),
        "skimage EllipseModel": _skimage,
    })
    return out


def sample_t(arc: float) -> np.ndarray:
    full = math.isclose(arc, 2 * math.pi)
    return np.linspace(0.0, arc, N_POINTS, endpoint=not full)


def _params(e: Ellipse) -> np.ndarray:
    return np.array([e.center[0], e.center[1], e.semi_axes[0], e.semi_axes[1]])


def accuracy(trials: int, seed: int = 0) -> list[dict]:
    """Per regime and method: RMS error / KCR standard deviation of cx, cy, a, b."""
    rows = []
    methods = fitters()
    truth = _params(TRUTH)
    for name, arc, sigma in REGIMES:
        t = sample_t(arc)
        bound = np.sqrt(np.diag(visionfit.kcr_bound(TRUTH, t, sigma))[:4])
        clean = TRUTH.point_at(t)
        rng = np.random.default_rng(seed)
        noisy = [clean + rng.normal(0.0, sigma, clean.shape) for _ in range(trials)]
        for method, run in methods.items():
            errors, failures = [], 0
            for pts in noisy:
                try:
                    e = run(pts)
                except (FitError, cv2.error):
                    e = None
                if e is None:
                    failures += 1
                    continue
                errors.append(_params(e) - truth)
            ratio = (np.sqrt(np.mean(np.square(errors), axis=0)) / bound
                     if errors else np.full(4, math.nan))
            bias = (np.mean(errors, axis=0) / bound) if errors else np.full(4, math.nan)
            rows.append({"regime": name, "method": method, "ratios": ratio, "bias": bias,
                         "mean": float(np.mean(ratio)), "failures": failures, "trials": trials})
    return rows


def bias_table(rows, regime) -> str:
    lines = ["| method | cx | cy | a | b |", "|---|---|---|---|---|"]
    for r in rows:
        if r["regime"] == regime:
            cells = ("-" if math.isnan(v) else f"{v:+.2f}" for v in r["bias"])
            lines.append(f"| {r['method']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def accuracy_table(rows) -> str:
    regimes = [r[0] for r in REGIMES]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    by = {(r["regime"], r["method"]): r for r in rows}
    head = "| method | " + " | ".join(regimes) + " |\n|---|" + "---|" * len(regimes) + "\n"
    lines = []
    for m in methods:
        cells = []
        for g in regimes:
            r = by[(g, m)]
            cell = f"{r['mean']:.3f} ({r['ratios'].max():.3f})"
            if r["failures"]:
                cell += f", {r['failures']} fail"
            cells.append(cell)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


# --- speed ---------------------------------------------------------------------------

def best_time(fn, repeats: int, min_time: float = 0.05) -> float:
    """Fastest time per call of fn over ``10 * repeats`` samples, each looping over
    enough calls to last about min_time: on a shared machine the minimum is the run
    least disturbed by other work, for fn and its peer alike."""
    fn()
    single = min(interleaved_medians([fn], 1)[0] for _ in range(5))
    calls = max(1, int(min_time / max(single, 1e-9)))
    return min(interleaved_medians([lambda: [fn() for _ in range(calls)]], 1)[0]
               for _ in range(10 * repeats)) / calls


def interleaved_minimums(funcs, repeat: int) -> list[float]:
    """The fastest of ``repeat`` rounds in which each function is timed in turn."""
    rounds = [interleaved_medians(funcs, 1) for _ in range(repeat)]
    return [min(times) for times in zip(*rounds)]


def noisy_ellipse(n: int, sigma: float = 1.0, seed: int = 1) -> np.ndarray:
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return TRUTH.point_at(t) + np.random.default_rng(seed).normal(0.0, sigma, (n, 2))


def latency(sizes, repeats: int, min_time: float) -> tuple[str, dict]:
    head = ("| method | " + " | ".join(f"{n} pts" for n in sizes) + " |\n|---|"
            + "---|" * len(sizes) + "\n")
    data = {n: noisy_ellipse(n) for n in sizes}
    f32 = {n: p.astype(np.float32) for n, p in data.items()}
    peers = {n: (best_time(lambda n=n: cv2.fitEllipse(f32[n]), repeats, min_time),
                 best_time(lambda n=n: cv2.fitEllipseDirect(f32[n]), repeats, min_time)) for n in sizes}
    lines, ratios = [], {}
    for label, i in (("cv2.fitEllipse", 0), ("cv2.fitEllipseDirect", 1)):
        lines.append(f"| {label} | " + " | ".join(f"{peers[n][i] * 1e6:.0f} us" for n in sizes) + " |")
    for m in visionfit.METHODS:
        cells = []
        for n in sizes:
            t = best_time(lambda n=n, m=m: visionfit.fit(data[n], m), repeats, min_time)
            ratios[m, n] = (t / peers[n][0], t / peers[n][1])
            cells.append(f"{t * 1e6:.0f} us ({t / peers[n][0]:.1f}x / {t / peers[n][1]:.1f}x)")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    note = ("\nCells: time per call, then (ratio to cv2.fitEllipse / ratio to "
            "cv2.fitEllipseDirect); cv2 gets float32 points prepared in advance.\n")
    return head + "\n".join(lines) + "\n" + note, ratios


def _columns(results):
    return results.centers, results.semi_axes, results.angles


def batch_sets(n_sets: int, n_points: int) -> list[np.ndarray]:
    """The point sets of :func:`batch`: noisy arcs (half to full) of random ellipses, seed 2."""
    rng = np.random.default_rng(2)
    sets = []
    for _ in range(n_sets):
        e = Ellipse(rng.uniform(-50, 50, 2), rng.uniform(10, 100, 2), rng.uniform(0, math.pi))
        t0 = rng.uniform(0, 2 * math.pi)
        t = np.linspace(t0, t0 + rng.uniform(math.pi, 2 * math.pi), n_points)
        sets.append(e.point_at(t) + rng.normal(0, 0.5, (n_points, 2)))
    return sets


def batch(n_sets: int, n_points: int, repeats: int) -> tuple[str, dict]:
    sets = batch_sets(n_sets, n_points)
    f32 = [s.astype(np.float32) for s in sets]
    runs = [("`fit_many(sets, \"fitzgibbon\")`", "fitzgibbon", lambda rs: rs),
            ("the same, then reading every centre, semi-axes and angle (`centers`, `semi_axes`, `angles`)",
             "fitzgibbon", _columns),
            ("the same, then reading every result's `ellipse`", "fitzgibbon",
             lambda rs: [r.ellipse for r in rs]),
            ("the same, then reading every result's `rms_orthogonal`", "fitzgibbon",
             lambda rs: [r.rms_orthogonal for r in rs]),
            ("`fit_many(sets, \"taubin\")`, then the columns", "taubin", _columns),
            ("`fit_many(sets, \"hyper\")`, then the columns", "hyper", _columns)]
    funcs = [lambda: [cv2.fitEllipseDirect(s) for s in f32],
             lambda: [cv2.fitEllipseDirect(s.astype(np.float32)) for s in sets]]
    funcs += [lambda method=method, use=use: use(visionfit.fit_many(sets, method)) for _, method, use in runs]
    for func in funcs:
        func()
    loop, loop64, *times = interleaved_minimums(funcs, repeats)
    lines = ["| what | time | speed-up over the cv2 loop |", "|---|---|---|",
             f"| Python loop of cv2.fitEllipseDirect (float32 prepared in advance) | {loop * 1e3:.1f} ms | 1.00x |",
             f"| the same loop converting each float64 set | {loop64 * 1e3:.1f} ms | {loop / loop64:.2f}x |"]
    for (label, _, _), t in zip(runs, times):
        lines.append(f"| {label} | {t * 1e3:.1f} ms | {loop / t:.2f}x |")
    fitz = times[1]
    lines.append(f"\ntaubin takes {times[4] / fitz:.2f}x and hyper {times[5] / fitz:.2f}x the time of fitzgibbon "
                 "(each with the columns read).\n")
    measured = {"columns": loop / times[1], "ellipses": loop / times[2], "taubin": times[4] / fitz,
                "hyper": times[5] / fitz}
    return "\n".join(lines) + "\n", measured


def scaling(sizes, repeats: int) -> tuple[str, dict]:
    lines = ["| points | geometric | cv2.fitEllipse | ratio |", "|---|---|---|---|"]
    times = {}
    for n in sizes:
        pts = noisy_ellipse(n)
        f32 = pts.astype(np.float32)
        g = best_time(lambda pts=pts: visionfit.fit(pts, "geometric"), repeats, 0)
        c = best_time(lambda f32=f32: cv2.fitEllipse(f32), repeats)
        times[n] = (g, c)
        lines.append(f"| {n} | {g * 1e3:.2f} ms | {c * 1e3:.3f} ms | {g / c:.1f}x |")
    return "\n".join(lines) + "\n", times


#: The speed targets: (what, measured key, the bound, "max" or "min").
TARGETS = [
    ("`fit(pts20, \"fitzgibbon\")` / cv2.fitEllipseDirect", "fitz20", 8.0, "max"),
    ("`fit(pts20, \"geometric\")` / cv2.fitEllipseDirect", "geo20", 40.0, "max"),
    ("slowest closed-form `fit` at 1,000 points / cv2.fitEllipse", "closed1000", 3.0, "max"),
    ("cv2.fitEllipseDirect loop / `fit_many` with the columns read", "columns", 2.0, "min"),
    ("cv2.fitEllipseDirect loop / `fit_many` with every `ellipse` read", "ellipses", 1.2, "min"),
    ("batched taubin / batched fitzgibbon", "taubin", 2.0, "max"),
    ("batched hyper / batched fitzgibbon", "hyper", 2.0, "max"),
    ("geometric fit at 100,000 points / cv2.fitEllipse", "geo100k", 12.0, "max"),
]

CLOSED_FORM = ("paton", "rosin", "gander", "bookstein", "fitzgibbon", "taubin", "hyper")


def targets_table(measured: dict) -> str:
    lines = ["| target | bound | measured | |", "|---|---|---|---|"]
    for label, key, bound, sense in TARGETS:
        if key not in measured:
            continue
        value = measured[key]
        met = value <= bound if sense == "max" else value >= bound
        word = "at most" if sense == "max" else "at least"
        lines.append(f"| {label} | {word} {bound:g}x | {value:.2f}x | {'met' if met else '**missed**'} |")
    return "\n".join(lines) + "\n"


@contextmanager
def busy_core(on: bool):
    """A CPU-bound process running beside the block (when ``on``)."""
    if not on:
        yield
        return
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        yield
    finally:
        spinner.kill()
        spinner.wait()


def speed(quick: bool, repeats: int, only: str | None = None) -> str:
    parts, measured = [], {}
    if only in (None, "speed"):
        sizes = [20, 100] if quick else [20, 100, 1000, 10000]
        text, ratios = latency(sizes, repeats, 0.002 if quick else 0.005)
        parts.append("## Latency per call\n\n" + text)
        measured["fitz20"], measured["geo20"] = ratios["fitzgibbon", 20][1], ratios["geometric", 20][1]
        if 1000 in sizes:
            measured["closed1000"] = max(ratios[m, 1000][0] for m in CLOSED_FORM)
    if only in (None, "speed", "many"):
        n_sets = 300 if quick else 10000
        text, many = batch(n_sets, 50, 3 if quick else 11)
        measured.update(many)
        parts.append(f"## Many fits at once: {n_sets} sets of 50 points\n\n" + text)
    if only == "many":
        return "\n".join(parts + ["## Targets\n\n" + targets_table(measured)])
    gsizes = [1000, 10000] if quick else [1000, 10000, 100000]
    text, times = scaling(gsizes, 1 if quick else 3)
    grow = times[gsizes[-1]][0] / times[gsizes[-2]][0]
    if gsizes[-1] == 100000:
        measured["geo100k"] = times[100000][0] / times[100000][1]
    parts.append("## Geometric fit against cv2.fitEllipse on the same points\n\n" + text
                 + f"\n10x more points ({gsizes[-2]} -> {gsizes[-1]}) cost {grow:.1f}x more time; at "
                 f"{gsizes[-1]} points the geometric fit takes {times[gsizes[-1]][0] * 1e3:.0f} ms, "
                 f"{times[gsizes[-1]][0] / times[gsizes[-1]][1]:.1f}x cv2.fitEllipse.\n")
    parts.append("## Targets\n\n" + targets_table(measured))
    return "\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few trials and small sizes (smoke run)")
    parser.add_argument("--trials", type=int, default=None, help="Monte-Carlo trials per regime")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_fit.md")
    parser.add_argument("--only", choices=["accuracy", "speed", "geometric", "many"], default=None,
                        help="one part; geometric: only the geometric fit against cv2.fitEllipse; "
                             "many: only the fits of many sets at once (fit_many against a cv2 loop)")
    parser.add_argument("--one-thread", action="store_true",
                        help="one BLAS and OpenCV thread (default: the environment as it is)")
    parser.add_argument("--busy", action="store_true",
                        help="run a CPU-bound process beside the speed measurements")
    parser.add_argument("--cpu-time", action="store_true",
                        help="time by the process's CPU time, not wall time (a loaded machine's time "
                             "slices then count for neither side)")
    args = parser.parse_args(argv)
    if args.cpu_time:
        timing.clock = time.process_time
    quick = args.quick
    trials = args.trials or (10 if quick else 300)
    repeats = 1 if quick else 5
    if args.one_thread:
        cv2.setNumThreads(1)
    flags = "".join(f" {f}" for f, on in ((f"--only {args.only}", args.only), ("--quick", quick),
                                            ("--one-thread", args.one_thread), ("--busy", args.busy),
                                            ("--cpu-time", args.cpu_time)) if on)
    threads = "one BLAS and OpenCV thread" if args.one_thread else "threads as in the environment"
    clock = "times are CPU time of the process" if args.cpu_time else "times are wall time"
    blas = os.environ.get("OPENBLAS_NUM_THREADS", "unset")
    parts = [(f"# visionfit fitting benchmark\n\nCommand: `python scripts/bench_fit.py{flags}`; numpy "
              f"{np.__version__}, OpenCV {cv2.__version__}, {threads} (OPENBLAS_NUM_THREADS {blas}); {clock}; "
              f"{os.cpu_count()} CPUs{'; a CPU-bound process running beside the speed part' if args.busy else ''}.\n")]
    if args.only in (None, "accuracy"):
        rows = accuracy(trials)
        hard = REGIMES[-1][0]
        parts.append(f"## Accuracy: RMS error / KCR bound ({trials} trials per regime)\n\n"
                     "Cells: mean over cx, cy, a, b (worst of the four). 1.0 is the limit for "
                     "unbiased estimators.\n\n" + accuracy_table(rows)
                     + f"\nMean error / KCR standard deviation (bias) in the hard regime ({hard}):\n\n"
                     + bias_table(rows, hard))
    if args.only in (None, "speed", "geometric", "many"):
        with busy_core(args.busy):
            parts.append(speed(quick, repeats, args.only))
    report = "\n".join(parts)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report)
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
