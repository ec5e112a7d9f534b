"""Figures of a run (matplotlib; imported only when a figure is asked for)."""

from __future__ import annotations

def plot_run(result, path=None, title=None):
    """theta(t) with the excitation dotted, s1(t), lam_n and lam_t.

    Returns the matplotlib figure; writes it when ``path`` is given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.series
    t = s["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True, constrained_layout=True)
    ax = axes[0]
    ax.plot(t, s["theta"], color="C0", lw=1.4, label="theta")
    ax.set_ylabel("angular displacement theta [rad]")
    ax2 = ax.twinx()
    ax2.plot(t, s["aX"], color="0.35", ls=":", lw=1.2, label="excitation a_X")
    ax2.set_ylabel("base acceleration a_X [m/s$^2$]")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper left", fontsize=8)
    for e in result.events:
        if e.kind in ("overturn", "slip-onset"):
            ax.axvline(e.t, color="C3" if e.kind == "overturn" else "C2", lw=0.8, alpha=0.6)
    axes[1].plot(t, s["s1"], color="C1", lw=1.2)
    axes[1].set_ylabel("contact point s1 [m or rad]")
    axes[2].plot(t, s["lam_n"] / 1e3, color="C0", lw=1.0, label="lam_n (normal)")
    axes[2].plot(t, s["lam_t"] / 1e3, color="C3", lw=1.0, label="lam_t (tangential)")
    axes[2].set_ylabel("contact force [kN]")
    axes[2].set_xlabel("time t [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
