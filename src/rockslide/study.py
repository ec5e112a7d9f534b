"""The paper's numerical study as one job, and resumable map sweeps.

This is the application layer: it ties the core (``sweep``, ``simulate``)
to the results store, progress display and figures.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from ._procs import frozen_for_fork
from .errors import ParameterError
from .excitation import Sine
from .integrate import NUMERICS, simulate
from .io import RunStore, make_progress
from .model import preset
from .sweep import SweepSpec, axis, frequency_amplitude_maps, key, make_executor
from .sweep.executors import Chunked

#: the unstated modelling choices compared in Fig. 4
VARIANTS = {
    "preset": {},
    "housner": {"impact": "housner"},
    "free-flight": {"pivot": "free-flight"},
}


def run_stored(
    inputs, out, key_fields, row_key, run, scheduler=None, workers=None, overwrite=False, progress=None, label="map",
):  # fmt: skip
    """Run a sweep with an executor, appending each finished row to the store ``out`` and resuming from it.

    ``run(executor, cache, on_result, add_total)`` does the sweep; ``cache``
    maps the stored rows by ``row_key(row)``; ``key_fields``: the columns
    that identify a run in the store; ``on_result(row)`` stores a row (a
    :class:`~rockslide.sweep.executors.Chunked` callback: its ``many(rows)``
    the rows of a chunk together).
    """

    def run_one(executor, caches, on_result, add_total):
        one = Chunked(lambda row: on_result(0, row), lambda rows: on_result.many([(0, r) for r in rows]))
        return [run(executor, caches[0], one, add_total)]

    return run_stored_many([inputs], [out], key_fields, row_key, run_one, scheduler, workers, overwrite, progress, label)[0]


def run_stored_many(
    inputs, outs, key_fields, row_key, run, scheduler=None, workers=None, overwrite=False, progress=None, label="maps",
):  # fmt: skip
    """Several sweeps run together, each with its store: ``inputs[i]`` and ``outs[i]`` (``None``: not stored).

    ``run(executor, caches, on_result, add_total)`` does the sweeps and
    returns their results; ``caches[i]`` maps the stored rows of sweep
    ``i`` by ``row_key(row)``; ``on_result(i, row)`` stores a new row of
    sweep ``i`` (a :class:`~rockslide.sweep.executors.Chunked` callback: its
    ``many`` takes the ``(i, row)`` of a chunk's runs, which the stores
    write together).  One progress bar (``label``) counts the runs of all.
    """
    progress = progress or make_progress(quiet=True)
    # an executor passed in belongs to the caller (it may serve several sweeps): it is not closed here
    own = not hasattr(scheduler, "map_unordered")
    executor = make_executor(scheduler, workers)
    stores: list = []
    try:
        for inp, out in zip(inputs, outs, strict=True):
            # the runs of a store come from one revision of the integrator: another one's are not resumed
            inp = {**inp, "numerics": NUMERICS}
            stores.append(RunStore(out, inp, overwrite=overwrite, key_fields=key_fields) if out is not None else None)
        caches = [{row_key(r): r for r in store.load()} if store else {} for store in stores]
    except Exception:
        for store in stores:
            if store is not None:
                store.close()
        if own:
            executor.close()
        raise

    def store_one(i, row):
        if stores[i] is not None:
            stores[i].append(row)
        progress.advance()

    def store_chunk(items):
        # a chunk's rows complete together: each store writes its share of them at once
        by_store: dict[int, list] = {}
        for i, row in items:
            by_store.setdefault(i, []).append(row)
        for i, rows in by_store.items():
            if stores[i] is not None:
                stores[i].extend(rows)
        progress.advance(len(items))

    on_result = Chunked(store_one, store_chunk)

    executor.start()
    progress.start(label)
    outcome = "failed"
    try:
        result = run(executor, caches, on_result, progress.add_total)
        outcome = "done"
        return result
    except KeyboardInterrupt:
        outcome = "stopped"
        raise
    finally:
        # a sweep that did not finish ends its runs in progress at once (they may be long)
        if own or outcome != "done":
            executor.close(abort=outcome != "done")
        progress.stop(outcome)
        for store in stores:
            if store is not None:
                store.close()


def run_map(spec: SweepSpec, out=None, scheduler=None, workers=None, overwrite=False, progress=None, label="map"):
    """Run a map, appending each finished run to ``out`` and resuming from it."""
    return run_maps([spec], [out], scheduler, workers, overwrite, progress, label)[0]


def run_maps(specs, outs, scheduler=None, workers=None, overwrite=False, progress=None, label="maps"):
    """Run several maps together (:func:`~rockslide.sweep.grid.frequency_amplitude_maps`), each stored in ``outs[i]``."""
    return run_stored_many(
        [spec.inputs() for spec in specs], outs, ("frequency", "amplitude"), lambda r: key(r["frequency"], r["amplitude"]),
        lambda *a: frequency_amplitude_maps(specs, *a), scheduler, workers, overwrite, progress, label,
    )  # fmt: skip


def study_specs(quick: bool):
    """Sweep specifications of the study: (variant, model) -> SweepSpec."""
    if quick:
        freqs, amps, tol = axis(0.1, 1.5, 0.2, "frequency"), axis(5.0, 30.0, 1.0, "amplitude"), 0.05
    else:
        freqs, amps, tol = axis(0.1, 1.5, 0.05, "frequency"), axis(5.0, 30.0, 0.1, "amplitude"), 0.01
    return {
        (variant, slide): SweepSpec("nozaki2009", slide, dict(over), freqs, amps, tol)
        for variant, over in VARIANTS.items()
        for slide in (False, True)
    }


def direct_runs():
    """The runs of Figs. 5-10: A = 11 m/s^2 at 0.5 and 1.2 Hz, both models."""
    return {(slide, f): simulate(preset("nozaki2009", slide=slide), Sine(11.0, f), 10.0) for f in (0.5, 1.2) for slide in (False, True)}


def _line(ok: bool, text: str) -> str:
    return f"- {'HOLDS' if ok else 'FAILS'}: {text}"


def paper_checks(runs, maps, tol):
    """One line per reported outcome of the paper: the table :data:`rockslide.claims.CLAIMS`."""
    from .claims import CLAIMS

    return [_line(*claim.check(runs, maps, tol)) for claim in CLAIMS]


def _band(b) -> str:
    return "-" if b is None else f"{b[0]:g}-{b[1]:g}"


def threshold_table(maps, freqs=(0.3, 0.7, 1.1, 1.3, 1.5)) -> list[str]:
    """Thresholds (the lowest amplitude seen per class) and mixed bands at some frequencies."""
    out = [
        "| variant | model | f [Hz] | rocking A [m/s^2] | its mixed band | overturning A [m/s^2] | its mixed band | safe islands above it |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (variant, slide), mp in maps.items():
        for t in mp.thresholds:
            if any(abs(t["frequency"] - f) < 1e-9 for f in freqs):
                isl = ", ".join(f"{a:g}-{b:g}" for a, b in t["islands"]) or "none"
                out.append(
                    f"| {variant} | {'slide' if slide else 'no-slide'} | {t['frequency']:g} | {t['rocking_threshold']} | "
                    f"{_band(t['rocking_band'])} | {t['overturning_threshold']} | {_band(t['overturning_band'])} | {isl} |"
                )
    return out


def cost_lines(maps, tol) -> list[str]:
    """How many runs the thresholds cost beyond the classification grids."""
    grid = sum(mp.runs()["grid"] for mp in maps.values())
    scan = sum(mp.runs()["scan"] for mp in maps.values())
    return [
        "Each threshold is the lowest amplitude at which its class was seen: the grid interval where the class first",
        f"appears is scanned upwards at {tol:g} m/s^2 (outcomes near a threshold need not be monotone in the amplitude).",
        "A mixed band runs from there to the highest amplitude at which the class changes again (- : none).",
        f"The thresholds cost {scan} runs beyond the {grid} runs of the grids.",
    ]


def reproduce(out="rockslide-study", quick=False, scheduler=None, workers=None, overwrite=False, quiet=False, stream=None):
    """Run the whole study; write figures, data and ``report.md`` to ``out``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a directory")
    out.mkdir(parents=True, exist_ok=True)
    data = out / ("data-quick" if quick else "data")
    data.mkdir(exist_ok=True)
    progress = make_progress(quiet=quiet, stream=stream)
    timings = {}
    t0 = time.perf_counter()
    runs = direct_runs()
    timings["direct runs (Figs. 5-10)"] = time.perf_counter() - t0
    for (slide, f), r in runs.items():
        r.to_csv(data / f"run-{'slide' if slide else 'no-slide'}-{f:g}Hz.csv")
    specs = study_specs(quick)
    # one executor for every map: its workers start once
    executor = make_executor(scheduler, workers)
    try:
        # the workers start first (they fork a process with one thread); the figures'
        # matplotlib is then made ready in a thread while the sweeps run
        executor.start()
        drawing = threading.Thread(target=_prepare_drawing, daemon=True)
        drawing.start()
        # the maps together: the workers go from one map's runs to the next without waiting
        t1 = time.perf_counter()
        names = [f"{variant}-{'slide' if slide else 'no-slide'}" for variant, slide in specs]
        done = run_maps(
            list(specs.values()), [data / f"map-{name}.parquet" for name in names], executor, workers, overwrite, progress,
            label=f"{len(specs)} maps",
        )  # fmt: skip
        maps = dict(zip(specs, done, strict=True))
        timings[f"sweeps ({len(specs)} maps, {sum(len(m.rows) for m in done)} runs)"] = time.perf_counter() - t1
    finally:
        if executor is not scheduler:
            executor.close()
    drawing.join()
    t1 = time.perf_counter()
    figs = render_figures(figure_jobs(runs, maps, out), workers)
    timings["figures"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    tol = next(iter(specs.values())).tol
    checks = paper_checks(runs, maps, tol)
    _write_report(out / "report.md", quick, checks, maps, timings, figs, out)
    thresholds = {f"{v}-{'slide' if s else 'no-slide'}": m.to_json() for (v, s), m in maps.items()}
    (out / "thresholds.json").write_text(json.dumps(thresholds, indent=1))
    return {"checks": checks, "timings": timings, "figures": [str(f) for f in figs], "maps": maps}


def _prepare_drawing() -> None:
    """:func:`rockslide.plot.prepare`, quietly: a failure there shows where the figures are drawn."""
    from . import plot

    try:
        plot.prepare()
    except Exception:  # noqa: BLE001 (reported by the drawing itself)
        pass


def figure_jobs(runs, maps, out: Path) -> list:
    """The study's figures as ``(plot function name, args, kwargs)``, the slowest first."""
    jobs: list = []
    for variant in VARIANTS:
        stem = "fig4" if variant == "preset" else f"fig4-{variant}"
        jobs.append(("fig4", (maps[(variant, False)], maps[(variant, True)], out / stem), {"title": _variant_title(variant)}))
    at_05 = {"without slide": runs[(False, 0.5)], "with slide": runs[(True, 0.5)]}
    jobs += [
        ("fig5", (runs[(False, 1.2)], runs[(True, 1.2)], out / "fig5"), {}),
        ("fig_theta", (at_05, out / "fig6", "Fig. 6: angular displacement, 0.5 Hz"), {}),
        ("fig_s1", (at_05, out / "fig7", "Fig. 7: transfer of the contact point, 0.5 Hz"), {}),
        ("fig_theta", ({"without slide": runs[(False, 1.2)]}, out / "fig8", "Fig. 8: angular displacement without slide, 1.2 Hz"), {}),
        ("fig_theta", ({"with slide": runs[(True, 1.2)]}, out / "fig9", "Fig. 9: angular displacement with slide, 1.2 Hz"), {}),
        ("fig_s1", ({"with slide": runs[(True, 1.2)]}, out / "fig10", "Fig. 10: transfer of the contact point with slide, 1.2 Hz"), {}),
    ]
    return jobs


def _draw(job) -> list:
    from . import plot

    name, args, kwargs = job
    return getattr(plot, name)(*args, **kwargs)


def render_figures(jobs, workers=None) -> list:
    """Draw the figure jobs (:func:`figure_jobs`); returns the paths written, in the jobs' order.

    matplotlib draws on one core: with several cores and a process that may
    fork (Linux, no other thread running), the figures are drawn by forked
    processes at once; otherwise one after the other here.
    """
    import multiprocessing as mp
    import os
    import sys
    from concurrent.futures import ProcessPoolExecutor

    n = min(len(jobs), workers or os.cpu_count() or 1)
    if n < 2 or not sys.platform.startswith("linux") or threading.active_count() > 1:
        return [p for job in jobs for p in _draw(job)]
    from . import plot

    plot.prepare()  # matplotlib imported once, before the fork
    with frozen_for_fork(), ProcessPoolExecutor(n, mp_context=mp.get_context("fork")) as pool:
        return [p for paths in pool.map(_draw, jobs) for p in paths]


def _variant_title(variant):
    return {
        "preset": "Fig. 4: limits of rocking and overturning (nozaki2009: ratio 1.0 impacts, bilateral pivot)",
        "housner": "Fig. 4 with housner impacts",
        "free-flight": "Fig. 4 with a free-flight pivot",
    }[variant]


def _failed_lines(maps) -> list[str]:
    """Runs that ended failed, per map, with their first message (drawn dark grey in Fig. 4)."""
    out = []
    for (variant, slide), mp in maps.items():
        failed = [r for r in mp.rows if r["class"] == "failed"]
        if failed:
            name = f"{variant}-{'slide' if slide else 'no-slide'}"
            out.append(f"- {name}: {len(failed)} of {len(mp.rows)} runs failed, e.g. {failed[0]['message']}")
    if not out:
        return ["No run failed.", ""]
    return ["Runs that failed (dark grey in the maps; not counted as rest or rocking):", "", *out, ""]


def _write_report(path, quick, checks, maps, timings, figs, out):
    from ._version import __version__

    lines = [
        "# rockslide: the paper's numerical study",
        "",
        f"rockslide {__version__}, {'quick (coarse grid)' if quick else 'full study'}; nozaki2009 preset, A in m/s^2, runs of 10 s.",
        "",
        "## The paper's reported outcomes",
        "",
        *checks,
        "",
        "## Thresholds",
        "",
        *cost_lines(maps, next(iter(maps.values())).spec.tol),
        "",
        *threshold_table(maps),
        "",
        "All frequencies are in `thresholds.json`; every run is in `data*/map-*.parquet`.",
        "",
        "## How much the unstated choices matter",
        "",
        "Fig. 4 is drawn for the preset's choices (ratio 1.0 impacts, bilateral pivot) in `fig4.png`, with housner",
        "impacts in `fig4-housner.png`, and with a free-flight pivot in `fig4-free-flight.png`.",
        "",
        *_failed_lines(maps),
        "## Wall time",
        "",
        "| part | seconds |",
        "|---|---|",
        *[f"| {k} | {v:.1f} |" for k, v in timings.items()],
        "",
        "## Figures",
        "",
        *[f"- `{Path(f).relative_to(out)}`" for f in figs],
        "",
    ]
    Path(path).write_text("\n".join(lines))


def spectrum(spec, out=None, scheduler=None, workers=None, overwrite=False, progress=None):
    """Run a rocking spectrum (see :mod:`rockslide.sweep.spectrum`), appending each run to ``out``."""
    from .sweep.spectrum import run_spectrum

    return run_stored(
        spec.inputs(), out, ("ratio", "amplitude"), lambda r: key(r["ratio"], r["amplitude"]),
        lambda *a: run_spectrum(spec, *a), scheduler, workers, overwrite, progress, "spectrum",
    )  # fmt: skip
