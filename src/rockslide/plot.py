"""Figures of a run (matplotlib; imported only when a figure is asked for)."""

from __future__ import annotations

import numpy as np

DPI = 100
#: resolution of the rasterized parts of an SVG (the cells of a map); its lines and text stay vectors
SVG_RASTER_DPI = 300
CLASS_COLORS = ("#e8e8e8", "#bcd7f0", "#f4b9b2")  # rest, rocking, overturned
FAILED_COLOR = "#6b6b6b"  # a run that ended failed (no consistent continuation, broken invariant)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def prepare() -> None:
    """Import matplotlib and load what its first drawing loads (fonts, the Agg renderer).

    Done once, before a fork, every child has it; done in a thread while
    other work runs, the figures later start at once.
    """
    import io

    plt = _plt()
    fig, ax = plt.subplots(figsize=(1.0, 1.0))
    ax.set_title("x")
    ax.plot([0.0, 1.0], [0.0, 1.0])
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)


def plot_run(result, path=None, title=None):
    """theta(t) with the excitation dotted, s1(t), lam_n and lam_t.

    Returns the matplotlib figure; writes it when ``path`` is given.
    """
    plt = _plt()
    s = result.series
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True, constrained_layout=True)
    _theta_with_excitation(axes[0], {"": result})
    for e in result.events:
        if e.kind in ("overturn", "slip-onset"):
            axes[0].axvline(e.t, color="C3" if e.kind == "overturn" else "C2", lw=0.8, alpha=0.6)
    _s1_by_site(axes[1], {"": result}, scale=1.0)
    axes[1].set_ylabel("contact point s1 [m or rad]")
    axes[2].plot(s["t"], s["lam_n"] / 1e3, color="C0", lw=1.0, label="lam_n (normal)")
    axes[2].plot(s["t"], s["lam_t"] / 1e3, color="C3", lw=1.0, label="lam_t (tangential)")
    axes[2].set_ylabel("contact force [kN]")
    axes[2].set_xlabel("time t [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(title)
    return _written(fig, path)


def _written(fig, path, dpi=120):
    """Write the figure to ``path`` (if given) and close it; returns it."""
    if path is not None:
        fig.savefig(path, dpi=dpi)
        _plt().close(fig)
    return fig


def _theta_with_excitation(ax, runs: dict):
    """theta(t) of the named runs, the first run's excitation dotted on a second axis."""
    for i, (name, r) in enumerate(runs.items()):
        end = f", overturns at {r.t_overturn:.2f} s" if r.t_overturn else ""
        label = f"theta, {name}{end}" if name else f"theta{end}"
        ax.plot(r.t, r.theta, color=f"C{i}", lw=1.5, ls=("-", "--", ":")[i % 3], label=label)
    ax.set_ylabel("angular displacement theta [rad]")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    r = next(iter(runs.values()))
    t = np.linspace(0.0, r.t_end, 2000)
    ax2.plot(t, r.excitation(t)[0], color="0.3", ls=":", lw=1.2, label="excitation a_X")
    ax2.set_ylabel("base acceleration a_X [m/s$^2$]")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper left", fontsize=8)


def _s1_by_site(ax, runs: dict, scale=1e3):
    """s1(t): one line per pivot site, broken where the other site pivots."""
    for i, (name, r) in enumerate(runs.items()):
        for j, site in enumerate(sorted(set(r.pivot) - {""})):
            y = np.where(r.pivot == site, r.s1 * scale, np.nan)
            label = f"s1 at {site}, {name}" if name else f"s1 at {site}"
            # runs differ by line style, so that identical runs still show both
            ax.plot(r.t, y, color=f"C{2 * i + j}", lw=1.3, ls=("-", "--", ":")[i % 3], label=label)
    ax.grid(alpha=0.3)
    if ax.get_lines():  # no pivot ever closed alone: nothing to name
        ax.legend(fontsize=8)


def _save(fig, stem):
    """Write ``stem.png`` and ``stem.svg``; returns both paths."""
    from pathlib import Path

    plt = _plt()
    stem = Path(stem)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.savefig(paths[0], dpi=DPI)
    # the layout found for the PNG holds for the SVG: not computed again
    fig.set_layout_engine("none")
    fig.savefig(paths[1], dpi=SVG_RASTER_DPI)
    plt.close(fig)
    return paths


def _limits(mp, which):
    f = [t["frequency"] for t in mp.thresholds]
    a = [np.nan if t[f"{which}_threshold"] is None else t[f"{which}_threshold"] for t in mp.thresholds]
    return np.array(f), np.array(a, dtype=float)


def _bands(ax, mp, color, label_suffix=""):
    """The mixed bands: per frequency, a bar from the lowest to the highest change of class."""
    for which, lw, offset in (("rocking", 5.0, -0.006), ("overturning", 2.5, 0.006)):
        f, lo, hi = [], [], []
        for t in mp.thresholds:
            band = t.get(f"{which}_band")
            if band is not None:
                f.append(t["frequency"] + offset)
                lo.append(band[0])
                hi.append(band[1])
        if f:
            ax.vlines(f, lo, hi, color=color, lw=lw, alpha=0.45, label=f"mixed band, {which}{label_suffix}")


def _edges(x):
    """Cell edges around grid values (half-way between neighbours)."""
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def _uniform(x) -> bool:
    """Equally spaced values (to 1e-6 of a step): their cells are the pixels of one image."""
    if x.size < 3:
        return True
    d = np.diff(x)
    return bool(np.all(np.abs(d - d[0]) <= 1e-6 * abs(d[0])))


def _cells(ax, x, y, grid, cmap):
    """Coloured cells around the grid values ``x`` (columns) and ``y`` (rows) of ``grid[row, col]``.

    The classes are the integers 0, 1, ... of ``cmap``'s colours, NaN none.
    On an equally spaced grid the cells are one image of one pixel per cell
    (an SVG holds it at that size, drawn unsmoothed); otherwise one
    quadrilateral per cell, rasterized in an SVG.
    """
    vmin, vmax = -0.5, cmap.N - 0.5
    ex, ey = _edges(x), _edges(y)
    if _uniform(x) and _uniform(y):
        ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, origin="lower", extent=(ex[0], ex[-1], ey[0], ey[-1]),
                  aspect="auto", interpolation="none")  # fmt: skip
    else:
        ax.pcolormesh(ex, ey, grid, cmap=cmap, vmin=vmin, vmax=vmax, shading="flat", rasterized=True)


def _map_background(ax, mp):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    f = np.array(mp.spec.frequencies)
    a = np.array(mp.spec.amplitudes)
    grid = mp.grid().astype(float).T
    grid[grid < 0] = np.nan

    # every class shown, failed runs too (the grid marks both failed and missing points -1)
    from .sweep import key

    failed = {key(r["frequency"], r["amplitude"]) for r in mp.rows if r["class"] == "failed"}
    for i, fi in enumerate(f):
        for j, aj in enumerate(a):
            if key(fi, aj) in failed:
                grid[j, i] = 3.0
    colors = (*CLASS_COLORS, FAILED_COLOR)
    _cells(ax, f, a, grid, ListedColormap(colors))
    names = ("rest", "rocking", "overturned", "failed")
    return [Patch(color=c, label=f"map: {n}") for c, n in zip(colors, names, strict=True) if n != "failed" or failed]


def plot_map(mp, path=None, title=None):
    """Classification map of one sweep with its rocking and overturning limits."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    patches = _map_background(ax, mp)
    for which, ls in (("rocking", "-"), ("overturning", ":")):
        f, a = _limits(mp, which)
        ax.plot(f, a, ls=ls, color="k", lw=2, marker="o", ms=3, label=f"{which} limit")
    _bands(ax, mp, "k")
    ax.set_xlabel("excitation frequency f [Hz]")
    ax.set_ylabel("acceleration amplitude A [m/s$^2$]")
    ax.legend(handles=ax.get_lines() + patches, loc="upper left", fontsize=8)
    ax.set_title(title or f"{mp.spec.preset}, {'slide' if mp.spec.slide else 'no slide'}")
    if path is not None:
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return fig


def fig4(map_noslide, map_slide, stem, title="Fig. 4: limit of rocking and overturning"):
    """Rocking (solid) and overturning (dotted) limits, without and with slide.

    Each panel shows its model's classification map behind both models'
    limits, and its model's mixed bands (where the class changes more than
    once along the amplitude) as bars; 1200 x 520 px.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), sharey=True, constrained_layout=True)
    colors = {False: "C3", True: "C0"}
    patches = []
    for ax, mp, name in ((axes[0], map_noslide, "(a) without slide"), (axes[1], map_slide, "(b) with slide")):
        # the legend shows every class either panel has
        patches = max(patches, _map_background(ax, mp), key=len)
        for m2, lab in ((map_noslide, "without slide"), (map_slide, "with slide")):
            own = m2 is mp
            for which, ls in (("rocking", "-"), ("overturning", ":")):
                f, a = _limits(m2, which)
                ax.plot(f, a, ls=ls, color=colors[m2.spec.slide], lw=2.2 if own else 1.0, alpha=1.0 if own else 0.6,
                        label=f"{which}, {lab}")  # fmt: skip
        _bands(ax, mp, colors[mp.spec.slide], f", {'with' if mp.spec.slide else 'without'} slide")
        ax.set_title(name)
        ax.set_xlabel("excitation frequency f [Hz]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("acceleration amplitude A [m/s$^2$]")
    bands = [c for ax in axes for c in ax.collections if c.get_label().startswith("mixed band")]
    fig.legend(handles=axes[1].get_lines() + bands + patches, loc="outside lower center", ncol=6, fontsize=8)
    fig.suptitle(title)
    return _save(fig, stem)


def fig5(res_noslide, res_slide, stem):
    """Moment about G of the contact force, without against with slide; 1000 x 450 px."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    ax.plot(res_noslide.t, res_noslide.moment / 1e3, color="C3", lw=1.3, label="without slide (constraint force)")
    ax.plot(res_slide.t, res_slide.moment / 1e3, color="C0", lw=1.3, label="with slide (friction)")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("moment about G [kN m]")
    ax.set_title("Fig. 5: rotational moment around the centre of mass, A = 11 m/s$^2$, f = 1.2 Hz")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, stem)


def fig_theta(runs: dict, stem, title):
    """theta(t) of the named runs with the excitation dotted; 1000 x 450 px."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    _theta_with_excitation(ax, runs)
    ax.set_xlabel("time t [s]")
    ax.set_title(title)
    return _save(fig, stem)


def fig_s1(runs: dict, stem, title):
    """Transfer of the contact point s1(t) of the named runs; 1000 x 450 px."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    _s1_by_site(ax, runs)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("contact point on the body s1 [mm]")
    ax.set_title(title)
    return _save(fig, stem)


def plot_fragility(fit, path=None, title=None):
    """Observed fractions per level, the fitted lognormal curve and its bootstrap band."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.5), constrained_layout=True)
    band = fit.band
    if band:
        ax.fill_between(band["x"], band["p05"], band["p95"], color="C0", alpha=0.2, label="5-95 % bootstrap band")
        x = np.array(band["x"])
    else:
        x = np.geomspace(fit.levels[0] / 2, fit.levels[-1] * 2, 60)
    ax.plot(x, fit.probability(x), color="C0", lw=2,
            label=f"lognormal fit: median {fit.median:.3g}, dispersion {fit.dispersion:.3g}")  # fmt: skip
    ax.plot(fit.levels, fit.fractions, "o", color="C3", label="observed fraction")
    for xv, f, n in zip(fit.levels, fit.fractions, fit.n, strict=True):
        ax.annotate(f"{int(n)}", (xv, f), textcoords="offset points", xytext=(4, 4), fontsize=7, color="0.4")
    ax.set_xlabel("PGA [m/s$^2$]" if fit.measure == "pga" else "scale factor")
    ax.set_ylabel(f"P({fit.outcome})")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    if title:
        ax.set_title(title)
    return _written(fig, path)


SPECTRUM_COLORS = {"none": "#e8e8e8", "safe": "#9fd39f", "mode1": "#f4b9b2", "mode2": "#d9685c", "failed": FAILED_COLOR}


def plot_spectrum(result, path=None, title=None):
    """Overturning spectrum: classes over (w_p / p, a_p / (g tan alpha)), the minimum overturning amplitude."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = _plt()
    spec = result.spec
    r = np.array(spec.ratios)
    a = np.array(spec.amplitudes)
    names = ("none", "safe", "mode1", "mode2", "failed")
    safe = set(result.safe())
    grid = np.full((a.size, r.size), np.nan)
    for row in result.rows:
        i, j = int(np.argmin(np.abs(r - row["ratio"]))), int(np.argmin(np.abs(a - row["amplitude"])))
        c = "safe" if (row["ratio"], row["amplitude"]) in safe else row["class"]
        grid[j, i] = names.index(c)

    fig, ax = plt.subplots(figsize=(8, 5.5), constrained_layout=True)
    colors = [SPECTRUM_COLORS[n] for n in names]
    _cells(ax, r, a, grid, ListedColormap(colors))
    first = result.minimum_overturning()
    xs = [k for k, v in first.items() if v is not None]
    ax.plot(xs, [first[k] for k in xs], "k-", lw=1.5, marker="o", ms=3, label="minimum overturning amplitude")
    labels = {"none": "no overturning", "safe": "safe region (above the minimum)", "mode1": "overturning without impact",
              "mode2": "overturning after impacts", "failed": "failed run"}  # fmt: skip
    present = {n for n in names if np.any(grid == names.index(n))}
    handles = ax.get_lines() + [Patch(color=SPECTRUM_COLORS[n], label=labels[n]) for n in names if n in present]
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    ax.set_xlabel("frequency ratio $\\omega_p / p$")
    ax.set_ylabel("amplitude ratio $a_p / (g \\tan\\alpha)$")
    ax.set_title(title or f"{spec.preset}: {spec.pulse} pulse")
    if path is not None:
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return fig


def _frame_states(result, fps, speed):
    s = result.series
    t = s["t"]
    if t.size == 0:
        raise ValueError("the run saved no states (save_dt < 0): nothing to animate")
    frames = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    idx = np.clip(np.searchsorted(t, frames, side="right") - 1, 0, t.size - 1)
    return frames, idx


def animate_run(result, path=None, fps=25, speed=1.0, force_scale=None):
    """The body, its base, the contact points and forces, time and state, frame by frame.

    ``speed``: simulated seconds per second of film (1 = real time).  Writes
    ``path`` (``.gif`` with Pillow, ``.mp4`` with ffmpeg) when given; returns
    the matplotlib animation.
    """
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    if path is not None:
        kind = str(path).lower().rsplit(".", 1)[-1]
        if kind not in ("gif", "mp4"):
            raise ValueError(f"animation file {str(path)!r}: expected a name ending in .gif or .mp4")
        if kind == "mp4" and not FFMpegWriter.isAvailable():
            raise ValueError("writing .mp4 needs ffmpeg on the PATH; write a .gif instead")
    plt = _plt()
    model = result.model
    s = result.series
    frames, idx = _frame_states(result, fps, speed)
    outline = model.outline()
    size = float(np.max(np.ptp(outline, axis=0)))
    Mg = model.body.M * model.g
    force_scale = force_scale or 0.5 * size / Mg  # M g drawn as half the body's size
    _, S = model.pack()
    xs = np.interp(frames, s["t"], s["X"])
    ys = np.interp(frames, s["t"], s["Y"])
    ths = np.interp(frames, s["t"], s["theta"])
    span = max(size, float(np.ptp(xs)) + size)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    cx = 0.5 * (np.min(xs) + np.max(xs))
    ax.set_xlim(cx - 0.8 * span, cx + 0.8 * span)
    ax.set_ylim(-0.25 * size, 1.35 * size + max(0.0, float(np.max(ys)) - model.rest[1]))
    ax.set_aspect("equal")
    for site in model.sites:
        if site.base.kind == 2:  # an arc on the base: the bump, drawn at least visible
            ax.add_patch(plt.Circle((site.base.cx, site.base.cy), max(site.base.r, 0.02 * size), color="0.4", zorder=3))
        else:
            base = site.base
            ax.axline((base.x, base.y), (base.x + base.tx, base.y + base.ty), color="0.3", lw=1.5)
    body = plt.Polygon(outline, closed=True, fc="#bcd7f0", ec="C0", lw=1.5)
    ax.add_patch(body)
    (g_dot,) = ax.plot([], [], "k+", ms=8)
    arrows = [ax.annotate("", xy=(0, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "C3", "lw": 1.5}) for _ in model.sites]
    (pts,) = ax.plot([], [], "o", color="C3", ms=4)
    text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9, family="monospace")
    ax.set_title(f"{model.name}")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    names = [site.name for site in model.sites]

    def draw(i):
        X, Y, th = xs[i], ys[i], ths[i]
        c, sn = np.cos(th), np.sin(th)
        world = np.column_stack([X + c * outline[:, 0] - sn * outline[:, 1], Y + sn * outline[:, 0] + c * outline[:, 1]])
        body.set_xy(world)
        g_dot.set_data([X], [Y])
        j = idx[i]
        state = s["state"][j]
        px, py = [], []
        for k, name in enumerate(names):
            ln, lt = s[f"lam_n_{name}"][j], s[f"lam_t_{name}"][j]
            arrows[k].set_visible(False)
            if np.isfinite(ln) and (ln != 0.0 or lt != 0.0):
                from .contact.geometry import body_point, nearest_feature

                f, _, s1, nx, ny = nearest_feature(S, k, X, Y, th)
                bx, by, _, _ = body_point(S[k, f], X, Y, th, s1)
                fx, fy = ln * nx + lt * ny, ln * ny - lt * nx
                arrows[k].xy = (bx + force_scale * fx, by + force_scale * fy)
                arrows[k].set_position((bx, by))
                arrows[k].set_visible(True)
                px.append(bx)
                py.append(by)
        pts.set_data(px, py)
        text.set_text(f"t = {frames[i]:6.3f} s\n{state}")
        return (body, g_dot, pts, text, *arrows)

    anim = FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps, blit=False)
    if path is not None:
        writer = PillowWriter(fps=fps) if str(path).lower().endswith(".gif") else FFMpegWriter(fps=fps)
        anim.save(str(path), writer=writer)
        plt.close(fig)
    return anim
