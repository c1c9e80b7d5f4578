"""Figures like the paper's (§5): path, tracking error z1 with its region, thrust, fault profile.

Matplotlib is imported only when a figure is made. By default only its object-oriented API
with the Agg canvas is used (no pyplot, no display, no global backend switch), so plotting
works on a headless machine and in threads, and importing ``auvftc`` does not import
matplotlib. With ``pyplot=True`` (the default of ``plot_result`` without `out` when
``matplotlib.pyplot`` is already imported) the figures are made by pyplot instead, so that
``plt.show()`` and notebooks display them.

Units: time in s, positions in m, angles in rad, thrust in N; K (loss of effectiveness) is
dimensionless in [0, 1]. Thrusters are numbered from 0, as in the Python API
(``scenario.with_fault(4, ...)`` is "thruster 4").
"""

from __future__ import annotations

import contextlib
import math
import sys
import textwrap
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Union

import numpy as np

from . import _atomic

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .results import Result

PathLike = Union[str, Path]

#: Resolution of the written PNGs (dots per inch).
DPI = 100
#: At most this many points per plotted line (longer logs are decimated for speed only).
MAX_POINTS = 2500
#: Figure kinds, in order: file suffix -> what it shows. ``plot_result`` writes the paper's
#: four (``PAPER_KINDS``) by default, every kind with ``kinds="all"``.
FIGURE_KINDS = {
    "path": "3-D path with the desired trajectory (6-DOF) or yaw angle vs desired (1-DOF); a "
            "set-point is marked",
    "z1": "tracking error z1 per DOF with the region band, t_transient and fault onsets",
    "thrust": "applied thrust per thruster (u* faint) with the amplitude limits",
    "fault": "fault profile of every faulty thruster: K(t) for losses, the delivered thrust "
             "and the stuck value for stuck thrusters",
    "state": "eta (with eta_d) and nu per DOF over time",
    "error": "e = eta - eta_d per DOF (angles wrapped) with the region band",
    "current": "the ocean current (NED components, m/s) over time",
}
#: The paper's four figures (``plot_result``'s default).
PAPER_KINDS = ("path", "z1", "thrust", "fault")
#: Characters per title line before it wraps (no title is clipped).
TITLE_WIDTH = 90

_PYPLOT = [False]


@contextlib.contextmanager
def using_pyplot(on: bool = True) -> Iterator[None]:
    """Within the block, figures are made by ``matplotlib.pyplot`` (managed, shown by
    ``plt.show()``) instead of a bare Agg canvas."""
    old = _PYPLOT[0]
    _PYPLOT[0] = bool(on)
    try:
        yield
    finally:
        _PYPLOT[0] = old

_UNITS = {"x": "m", "y": "m", "z": "m", "roll": "rad", "pitch": "rad", "yaw": "rad"}


# ----------------------------------------------------------------------------------------------
# helpers


def _figure(figsize: tuple[float, float]) -> Figure:
    """A new figure: Agg-backed with no pyplot state, or pyplot's within ``using_pyplot``."""
    if _PYPLOT[0]:
        import matplotlib.pyplot as plt

        return plt.figure(figsize=figsize, dpi=DPI, layout="constrained")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def thruster_label(j: int, names: Sequence[str] | None = None) -> str:
    """How a thruster is named in every figure: its 0-based index, as in the API, and its
    name in the vehicle file when the result has one (``thruster 0 (T1)``)."""
    if names and j < len(names) and str(names[j]) not in ("", str(j)):
        return f"thruster {j} ({names[j]})"
    return f"thruster {j}"


def _names(result: Result) -> Sequence[str] | None:
    return getattr(result, "thruster_names", None)


def _wrap(text: str, width: int = TITLE_WIDTH) -> str:
    return "\n".join(textwrap.wrap(text, width=width, break_long_words=False,
                                    break_on_hyphens=False)) or text


def _save(fig: Figure, path: Path) -> Path:
    """Write `fig` as PNG to `path` atomically (temp file renamed on success)."""
    with _atomic.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
    return path


def _stride(n: int, max_points: int = MAX_POINTS) -> int:
    return max(1, math.ceil(n / max_points))


def _status_text(result: Result) -> str:
    """'finished', or 'diverged at t = 4.38 s (u_cmd[0] ...)' for a run that stopped."""
    info = result.status_info
    if result.status in ("diverged", "capsized"):
        t = info.get("t")
        q = info.get("quantity")
        at = f" at t = {float(t):.2f} s" if t is not None else ""
        return f"{result.status.name}{at}" + (f" ({q})" if q else "")
    if result.status == "interrupted":
        return "interrupted"
    return result.status.name


def _title(result: Result, what: str, width: int = TITLE_WIDTH) -> str:
    """'name — what — status', wrapped onto as many lines as it needs (never clipped)."""
    return _wrap(f"{result.scenario.name} — {what} — {_status_text(result)}", width)


def _region(result: Result) -> np.ndarray:
    reg = tuple(result.scenario.metric_region)
    n = result.scenario.n_dof
    return np.asarray(reg, dtype=float) if len(reg) == n else np.full(n, np.nan)


def _stop_marker(ax: Any, result: Result) -> None:
    """A red vertical line where a diverged or capsized run stopped."""
    if result.status in ("diverged", "capsized") and len(result.t):
        ax.axvline(float(result.t[-1]), color="red", lw=1.0, ls=":", label="stopped")


def _t_transient(result: Result) -> float:
    return float(getattr(result.scenario, "t_transient", 10.0))


def _onsets(result: Result) -> dict[float, list[int]]:
    """Fault onset time (s) -> the thrusters whose fault starts then (within the run)."""
    out: dict[float, list[int]] = {}
    t_end = float(result.t[-1]) if len(result.t) else 0.0
    for j, p in enumerate(result.scenario.faults):
        t0 = p.onset_time
        if t0 is not None and t0 <= t_end:
            out.setdefault(float(t0), []).append(j)
    return out


def _time_marks(ax: Any, result: Result, label: bool = True, transient: bool = True) -> None:
    """Labelled vertical lines: t_transient (where the *_after metrics start) and each fault
    onset (with its thrusters)."""
    if transient:
        tt = _t_transient(result)
        ax.axvline(tt, color="0.4", lw=0.8, ls=":",
                   label=f"t_transient = {tt:g} s" if label else None)
    for t0, js in sorted(_onsets(result).items()):
        who = ", ".join(str(j) for j in js)
        ax.axvline(t0, color="C3", lw=0.9, ls="-.", alpha=0.8,
                   label=(f"fault onset {t0:g} s (thruster{'s' if len(js) > 1 else ''} "
                          f"{who})") if label else None)

# ----------------------------------------------------------------------------------------------
# the four figures of one run


def figure_path(result: Result) -> Figure:
    """(a) 6-DOF: 3-D path (x, y, z in m; z is NED, down, drawn downwards) with the desired
    trajectory eta_d, the reference eta_R the law tracks (grey) and the start point. 1-DOF:
    yaw angle (rad) vs the desired psi_d and the reference psi_R. A path given as waypoints
    or samples (``auvftc.Waypoints``, ``auvftc.Sampled``) also shows them as markers."""
    t = result.t
    s = _stride(len(t))
    if result.scenario.n_dof == 6:
        fig = _figure((6.4, 5.2))
        ax = fig.add_subplot(projection="3d")
        eta, eta_d = result.eta[::s], result.eta_d[::s]
        ax.plot(eta_d[:, 0], eta_d[:, 1], eta_d[:, 2], "k--", lw=1.0, label="desired $\\eta_d$")
        if "eta_R" in result.arrays:
            eta_r = result.eta_R[::s]
            ax.plot(eta_r[:, 0], eta_r[:, 1], eta_r[:, 2], color="0.6", lw=0.8,
                    label="reference $\\eta_R$")
        ax.plot(eta[:, 0], eta[:, 1], eta[:, 2], "C0", lw=1.4, label="AUV")
        given = _given_points(result)
        if given is not None:
            _, pts, label, style = given
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], **style, label=label)
        ax.scatter([result.eta[0, 0]], [result.eta[0, 1]], [result.eta[0, 2]], color="C3",
                   s=18, label="start")
        if np.allclose(result.eta_d[:, :3], result.eta_d[0, :3]):
            d = result.eta_d[0]
            ax.scatter([d[0]], [d[1]], [d[2]], color="k", marker="*", s=90,
                       label=f"set-point ({d[0]:g}, {d[1]:g}, {d[2]:g}) m")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m, down)")
        ax.invert_zaxis()
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title(_title(result, "path"), fontsize=9)
        return fig
    fig = _figure((7.0, 3.6))
    ax = fig.add_subplot()
    ax.plot(t[::s], result.eta_d[::s, 0], "k--", lw=1.0, label="desired $\\psi_d$")
    if "eta_R" in result.arrays:
        ax.plot(t[::s], result.eta_R[::s, 0], color="0.6", lw=0.8, label="reference $\\psi_R$")
    ax.plot(t[::s], result.eta[::s, 0], "C0", lw=1.2, label="yaw $\\psi$")
    given = _given_points(result)
    if given is not None:
        tk, pts, label, style = given
        ax.scatter(tk, pts[:, 0], **style, label=label)
    _finish_time_axes(ax, result, "yaw (rad)", "yaw angle")
    return fig


#: Most sample markers the path figure draws (every k-th sample beyond).
MAX_SAMPLE_MARKERS = 400


def _given_points(result: Result) -> tuple[np.ndarray, np.ndarray, str, dict] | None:
    """The waypoints or samples a user's path was given as, within the run's time span:
    (times in s, rows of DOF values, legend label, marker style); None for an analytic path."""
    from .scenario import Sampled, Waypoints

    tr = result.scenario.trajectory
    if isinstance(tr, Waypoints):
        tk, pts = np.asarray(tr.leg_times(), float), np.asarray(tr.points, float)
        label, style = f"waypoints ({len(pts)})", {"color": "k", "marker": "D", "s": 22}
    elif isinstance(tr, Sampled):
        tk, pts = np.asarray(tr.t, float), np.asarray(tr.values, float)
        label = f"samples ({len(pts)}, {tr.interpolation})"
        style = {"color": "k", "marker": ".", "s": 6}
    else:
        return None
    t_end = float(result.t[-1]) if len(result.t) else 0.0
    keep = tk <= t_end
    if isinstance(tr, Waypoints) or not keep.any():
        keep = np.ones(len(tk), bool)  # every waypoint: the path's shape
    tk, pts = tk[keep], pts[keep]
    k = max(1, -(-len(tk) // MAX_SAMPLE_MARKERS))
    if k > 1:
        label += f", 1 in {k} drawn"
    return tk[::k], pts[::k], label, style


def _finish_time_axes(ax: Any, result: Result, ylabel: str, what: str) -> None:
    """Time marks, stop marker, labels, grid, legend and title of a single time-series axes."""
    _time_marks(ax, result)
    _stop_marker(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(_title(result, what), fontsize=9)


def _z1_axes(fig: Figure, n: int) -> list[Any]:
    if n == 6:
        axes = fig.subplots(3, 2, sharex=True)
        # left column: x, y, z; right column: roll, pitch, yaw
        return [axes[0, 0], axes[1, 0], axes[2, 0], axes[0, 1], axes[1, 1], axes[2, 1]]
    return [fig.add_subplot()]


def _draw_band(ax: Any, eps: float, t_transient: float, label: bool = False) -> None:
    if math.isfinite(eps):
        ax.axhspan(-eps, eps, color="C2", alpha=0.12, lw=0,
                   label="region $\\pm\\varepsilon$" if label else None)
        ax.axhline(eps, color="C2", lw=0.8, ls="--")
        ax.axhline(-eps, color="C2", lw=0.8, ls="--")
    ax.axvline(t_transient, color="0.4", lw=0.8, ls=":",
               label=f"t_transient = {t_transient:g} s" if label else None)


def _error_panels(result: Result, symbol: str,
                  draw: Callable[[Any, int, np.ndarray, int, float], None]
                  ) -> tuple[Figure, list]:
    """One panel per DOF with the region +-eps shaded, the t_transient and fault-onset marks
    and the stop marker; `draw(ax, i, t, stride, eps_i)` adds the curves; `symbol` labels the
    y axes. Returns the figure and its panels."""
    n = result.scenario.n_dof
    fig = _figure((9.0, 6.4) if n == 6 else (7.0, 3.6))
    axes = _z1_axes(fig, n)
    t = result.t
    s = _stride(len(t))
    eps = _region(result)
    names = result.dof_names
    for i, ax in enumerate(axes):
        _draw_band(ax, float(eps[i]), _t_transient(result), label=i == 0)
        _time_marks(ax, result, label=i == 0, transient=False)
        draw(ax, i, t, s, float(eps[i]))
        _stop_marker(ax, result)
        ax.set_ylabel(f"{symbol} {names[i]} ({_UNITS[names[i]]})", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    return fig, axes


def _has_reference_model(result: Result) -> bool:
    """Whether z1 = eta - eta_R differs from e = eta - eta_d: False for a law without a
    reference model (eta_R logged as eta_d, e.g. your own controller), whose z1 is e."""
    if "eta_R" not in result.arrays or "eta_d" not in result.arrays:
        return True
    return not np.array_equal(np.asarray(result.eta_R), np.asarray(result.eta_d))


def _mark_clipped(ax: Any, values: np.ndarray, limit: float, label: str, unit: str,
                  color: str) -> None:
    """Clip the axis to +-`limit` and say so in the panel: the curve leaves it, and by how
    much (the largest |value|)."""
    ax.set_ylim(-limit, limit)
    peak = float(np.nanmax(np.abs(values)))
    ax.text(0.99, 0.97, f"{label} clipped at \u00b1{limit:.3g} {unit} (max |{label}| = "
            f"{peak:.3g} {unit})", transform=ax.transAxes, ha="right", va="top", fontsize=6,
            color=color, bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 1})


def figure_z1(result: Result) -> Figure:
    """(b) z1 = eta - eta_R per DOF (m, rad) with the region +-eps1 shaded and a vertical
    line at t_transient (10 s), after which the paper's tables measure max |z1|; beside it
    (dashed) e = eta - eta_d, the error a user of the vehicle sees (angles wrapped). A panel
    whose e leaves +-4 eps1 is clipped there, and says so with the largest |e|. For a law
    without a reference model (z1 is e) only e is drawn, labelled as such."""
    ref = _has_reference_model(result)
    names = result.dof_names

    def draw(ax: Any, i: int, t: np.ndarray, s: int, eps: float) -> None:
        if ref:
            ax.plot(t[::s], result.z1[::s, i], "C0", lw=1.0, label="$z_1 = \\eta - \\eta_R$")
        if "e" in result.arrays:
            e_label = ("$e = \\eta - \\eta_d$" if ref else
                       "$e = \\eta - \\eta_d$ (no reference model: $z_1 = e$)")
            ax.plot(t[::s], result.e[::s, i], "C1", lw=0.8, ls="--" if ref else "-",
                    label=e_label)
            if np.nanmax(np.abs(result.e[:, i])) > 4.0 * eps:
                _mark_clipped(ax, result.e[:, i], 4.0 * eps, "e", _UNITS[names[i]], "C1")

    fig, axes = _error_panels(result, "$z_1$" if ref else "$e$", draw)
    what = ("tracking errors $z_1$ and $e$, region $\\pm\\varepsilon_1$ shaded" if ref else
            "error $e = \\eta - \\eta_d$ (the law has no reference model), region shaded")
    return _finish_dof_figure(fig, axes, result, what)


def _finish_dof_figure(fig: Figure, axes: list, result: Result, what: str) -> Figure:
    """Time labels on the bottom panels (both columns for 6 DOF), the figure legend from the
    first panel, and the title."""
    for ax in axes[-1:] + (axes[2:3] if len(axes) == 6 else []):
        ax.set_xlabel("t (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    _figure_legend(fig, axes[0], handles, labels)
    fig.suptitle(_title(result, what), fontsize=9)
    return fig


def figure_thrust(result: Result, zoom: float = 5.0) -> Figure:
    """(c) Thrust per thruster (N): applied thrust (solid) over the whole run with the amplitude
    limits u_min/u_max (dashed), and a zoom on the first `zoom` seconds with the law's raw u*
    (faint dotted), where the rate limit shapes the start."""
    sc = result.scenario
    names = _names(result)
    u_min = np.asarray(sc.thrusters.u_min, dtype=float)
    u_max = np.asarray(sc.thrusters.u_max, dtype=float)
    lo, hi = float(u_min.min()), float(u_max.max())
    span = hi - lo
    ylim = (lo - 0.12 * span / 2, hi + 0.12 * span / 2)
    fig = _figure((9.0, 6.0))
    ax_full, ax_zoom = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 2]})
    t = result.t
    s = _stride(len(t))
    m = result.u_applied.shape[1]
    for j in range(m):
        ax_full.plot(t[::s], result.u_applied[::s, j], color=f"C{j % 10}", lw=0.9,
                     label=thruster_label(j, names))
    n_zoom = int(np.searchsorted(t, min(zoom, float(t[-1]) if len(t) else zoom), side="right"))
    for j in range(m):
        ax_zoom.plot(t[:n_zoom], result.u_cmd[:n_zoom, j], color=f"C{j % 10}", lw=0.8,
                     ls=":", alpha=0.45)
        ax_zoom.plot(t[:n_zoom], result.u_applied[:n_zoom, j], color=f"C{j % 10}", lw=1.0)
    out_of_axis = bool(np.any(result.u_cmd > ylim[1]) or np.any(result.u_cmd < ylim[0]))
    for ax in (ax_full, ax_zoom):
        ax.axhline(hi, color="k", ls="--", lw=0.9)
        ax.axhline(lo, color="k", ls="--", lw=0.9)
        ax.set_ylim(*ylim)
        ax.set_ylabel("thrust (N)")
        ax.grid(alpha=0.3)
        _stop_marker(ax, result)
    _time_marks(ax_full, result, label=True, transient=False)
    ax_full.plot([], [], "k--", lw=0.9, label=f"limits {lo:g}/{hi:g} N")
    ax_full.legend(fontsize=7, ncol=min(m + 1, 5), loc="lower center",
                   bbox_to_anchor=(0.5, 1.0), frameon=False)
    ax_full.set_xlabel("t (s)")
    ax_zoom.set_xlabel("t (s)")
    note = "  (u* leaves the axis)" if out_of_axis else ""
    ax_zoom.set_title(f"first {zoom:g} s: applied (solid), law's u* (dotted){note}", fontsize=8)
    fig.suptitle(_title(result, "applied thrust per thruster"), fontsize=9)
    return fig


def figure_fault(result: Result) -> Figure:
    """(d) Fault profile of every faulty thruster (0-based index, as in the API): the loss of
    effectiveness k_ii(t) (0 healthy, 1 failed) of loss faults, with (dashed) the estimate
    k_hat the allocator used where fault estimation is on; and, for stuck thrusters, the
    delivered thrust (N) with the stuck value (clamped to the amplitude limits) marked."""
    sc = result.scenario
    names = _names(result)
    t = result.t
    s = _stride(len(t))
    K = result.K
    faulty = [(j, p) for j, p in enumerate(sc.faults) if p.KIND != "none"]
    stuck = [(j, p) for j, p in faulty if p.KIND == "stuck"]
    losses = [(j, p) for j, p in faulty if p.KIND != "stuck"]
    # a loss profile whose K never leaves 0 in the run (onset after the end) still gets a line
    fig = _figure((7.6, 5.6) if stuck and losses else (7.6, 3.8))
    axes = fig.subplots(2, 1, sharex=True) if stuck and losses else [fig.add_subplot()]
    ax_k = axes[0] if losses or not stuck else None
    ax_u = axes[-1] if stuck else None
    if ax_k is not None:
        for j, p in losses:
            ax_k.plot(t[::s], K[::s, j], color=f"C{j % 10}", lw=1.3,
                      label=f"{thruster_label(j, names)}: {p.describe()}")
        kh = result.arrays.get("k_hat")
        if kh is not None and np.any(kh != 0):
            for j in range(kh.shape[1]):
                if np.any(kh[:, j] > 0.05):
                    ax_k.plot(t[::s], kh[::s, j], color=f"C{j % 10}", lw=0.9, ls="--",
                              label=f"estimate $\\hat k$ {thruster_label(j, names)}")
        if not faulty:
            ax_k.plot(t[::s], K[::s, 0], color="0.5", lw=1.0, label="all thrusters healthy")
        ax_k.set_ylim(-0.05, 1.05)
        ax_k.set_ylabel("loss of effectiveness $k_{ii}$")
    if ax_u is not None:
        u_min = np.asarray(sc.thrusters.u_min, dtype=float)
        u_max = np.asarray(sc.thrusters.u_max, dtype=float)
        for j, p in stuck:
            value = float(np.clip(p.value, u_min[j], u_max[j]))
            clamped = "" if value == p.value else f", clamped to {value:g} N"
            ax_u.plot(t[::s], result.u_applied[::s, j], color=f"C{j % 10}", lw=1.2,
                      label=f"{thruster_label(j, names)} delivered: {p.describe()}{clamped}")
            ax_u.axhline(value, color=f"C{j % 10}", lw=0.8, ls="--")
            ax_u.annotate(f"stuck {value:g} N", (float(t[-1]) if len(t) else 0.0, value),
                          fontsize=7, ha="right", va="bottom", color=f"C{j % 10}")
        ax_u.set_ylabel("thrust (N)")
    for ax in axes:
        _time_marks(ax, result, label=ax is axes[0])
        _stop_marker(ax, result)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    what = ("fault profiles: " + "; ".join(f"{thruster_label(j, names)} {p.describe()}"
                                          for j, p in faulty)) if faulty else \
        "fault profile: all thrusters healthy"
    fig.suptitle(_title(result, what), fontsize=9)
    return fig


def _wrapped_error(result: Result) -> np.ndarray:
    """e = eta - eta_d (angles wrapped to (-pi, pi]): the logged ``e``, else computed."""
    if "e" in result.arrays:
        return np.asarray(result.e)
    e = np.asarray(result.eta - result.eta_d, dtype=float)
    ang = slice(3, 6) if e.shape[1] == 6 else slice(0, 1)
    e[:, ang] = (e[:, ang] + np.pi) % (2 * np.pi) - np.pi
    return e


def figure_state(result: Result) -> Figure:
    """eta (m, rad) with the desired eta_d (dashed) and nu (m/s, rad/s) per DOF over time."""
    n = result.scenario.n_dof
    t = result.t
    s = _stride(len(t))
    names = result.dof_names
    nu_names = ("u", "v", "w", "p", "q", "r") if n == 6 else ("r",)
    nu_units = ("m/s",) * 3 + ("rad/s",) * 3 if n == 6 else ("rad/s",)
    fig = _figure((10.0, 1.3 * n + 1.6))
    axes = fig.subplots(n, 2, sharex=True, squeeze=False)
    for i in range(n):
        a_eta, a_nu = axes[i, 0], axes[i, 1]
        a_eta.plot(t[::s], result.eta_d[::s, i], "k--", lw=0.9, label="desired $\\eta_d$")
        a_eta.plot(t[::s], result.eta[::s, i], "C0", lw=1.1, label="$\\eta$")
        a_eta.set_ylabel(f"{names[i]} ({_UNITS[names[i]]})", fontsize=8)
        a_nu.plot(t[::s], result.nu[::s, i], "C1", lw=1.0, label="$\\nu$")
        a_nu.set_ylabel(f"{nu_names[i]} ({nu_units[i]})", fontsize=8)
        for ax in (a_eta, a_nu):
            _time_marks(ax, result, label=i == 0 and ax is a_eta)
            _stop_marker(ax, result)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[0, 0].set_title("pose $\\eta$ (earth frame, NED)", fontsize=8)
    axes[0, 1].set_title("velocity $\\nu$ (body frame)", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    h2, l2 = axes[0, 1].get_legend_handles_labels()
    _figure_legend(fig, axes[0, 0], handles + h2, labels + l2)
    fig.suptitle(_title(result, "state $\\eta$, $\\nu$ over time"), fontsize=9)
    return fig


def figure_error(result: Result) -> Figure:
    """e = eta - eta_d per DOF (m, rad; angles wrapped): the error a user of the vehicle sees,
    with the region +-eps shaded and the t_transient and fault-onset marks."""
    e = _wrapped_error(result)

    def draw(ax: Any, i: int, t: np.ndarray, s: int, eps: float) -> None:
        ax.plot(t[::s], e[::s, i], "C1", lw=1.0, label="$e = \\eta - \\eta_d$")

    fig, axes = _error_panels(result, "$e$", draw)
    return _finish_dof_figure(fig, axes, result, "error to the desired path "
                              "$e = \\eta - \\eta_d$, region shaded")


def figure_current(result: Result) -> Figure:
    """The ocean current V_c (earth frame, NED components, m/s) the plant saw, and its speed."""
    t = result.t
    s = _stride(len(t))
    vc = np.asarray(result.current, dtype=float)
    fig = _figure((7.6, 3.6))
    ax = fig.add_subplot()
    for k, name in enumerate(("north", "east", "down")):
        ax.plot(t[::s], vc[::s, k], color=f"C{k}", lw=1.0, label=f"{name}")
    ax.plot(t[::s], np.linalg.norm(vc, axis=1)[::s], "k", lw=0.8, alpha=0.6, label="speed")
    cur = result.scenario.current
    if cur.enabled and cur.onset > 0:
        ax.axvline(cur.onset, color="C4", lw=0.9, ls="--",
                   label=f"current onset {cur.onset:g} s")
    what = "ocean current $V_c$ (NED)" + ("" if cur.enabled else ": disabled")
    _time_marks(ax, result)
    _stop_marker(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("current (m/s)")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    _figure_legend(fig, ax, handles, labels)
    ax.set_title(_title(result, what), fontsize=9)
    return fig


def _figure_legend(fig: Figure, ax: Any, handles: list[Any], labels: list[str]) -> None:
    """A legend below the axes (matplotlib >= 3.7), else inside the first axes."""
    import matplotlib

    major, minor = (int(x) for x in matplotlib.__version__.split(".")[:2])
    if (major, minor) >= (3, 7):
        fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 4),
                   fontsize=8)
    else:  # pragma: no cover - old matplotlib
        ax.legend(handles, labels, fontsize=7)


def _check_logged(result: Result) -> None:
    if "t" not in result.arrays or len(result.arrays["t"]) == 0:
        raise ValueError(f"result {result.scenario.name!r} has no logged arrays to plot "
                         "(simulate with log=True)")


_MAKERS = {"path": figure_path, "z1": figure_z1, "thrust": figure_thrust,
           "fault": figure_fault, "state": figure_state, "error": figure_error,
           "current": figure_current}


def _kinds(kinds: str | Sequence[str] | None) -> list[str]:
    if kinds is None:
        return list(PAPER_KINDS)
    if kinds == "all":
        return list(_MAKERS)
    chosen = [kinds] if isinstance(kinds, str) else list(kinds)
    bad = [k for k in chosen if k not in _MAKERS]
    if bad:
        from . import _core

        raise _core.ParameterError(
            f"invalid parameter `kinds` = {bad[0]!r}: expected \"all\" or some of "
            f"{list(_MAKERS)}")
    return chosen


def figures(result: Result, kinds: str | Sequence[str] | None = "all") -> dict[str, Figure]:
    """The figures of one run as matplotlib Figures, keyed by kind (``FIGURE_KINDS``)."""
    _check_logged(result)
    return {kind: _MAKERS[kind](result) for kind in _kinds(kinds)}


def plot_result(result: Result, out: PathLike | None = None, prefix: str | None = None,
                kinds: str | Sequence[str] | None = None,
                pyplot: bool | None = None) -> list[Path] | list[Figure]:
    """Plot one run like the paper's figures.

    kinds: which figures (``FIGURE_KINDS``): None for the paper's four (path, z1, thrust,
    fault), "all" for every kind (adds state, error, current), or a list.
    With `out` (a folder), write ``<out>/<prefix>-<kind>.png`` (prefix: the scenario name),
    each atomically, and return their paths. Without `out`, return the matplotlib Figures
    (nothing is written). pyplot: make them with ``matplotlib.pyplot`` so that ``plt.show()``
    and notebooks display them; default (None): True without `out` when matplotlib.pyplot is
    already imported (you are using pyplot), else False (a bare Agg canvas, thread-safe).
    A diverged run is plotted up to where it stopped, with the status in every title.
    """
    chosen = _kinds(kinds)
    _check_logged(result)
    if pyplot is None:
        pyplot = out is None and "matplotlib.pyplot" in sys.modules
    with using_pyplot(bool(pyplot)):
        if out is None:
            return [_MAKERS[k](result) for k in chosen]
        folder = Path(out)
        prefix = prefix or result.scenario.name
        paths: list[Path] = []
        for kind in chosen:
            fig = _MAKERS[kind](result)
            paths.append(_save(fig, folder / f"{prefix}-{kind}.png"))
            if pyplot:
                import matplotlib.pyplot as plt

                plt.close(fig)
        return paths


# ----------------------------------------------------------------------------------------------
# comparison


def plot_comparison(results: Sequence[Result], out: PathLike, name: str,
                    labels: Sequence[str] | None = None,
                    styles: Sequence[dict[str, Any]] | None = None,
                    marks: Sequence[tuple[float, str]] = (),
                    title: str | None = None) -> Path:
    """Overlay z1 per DOF (m, rad) of several runs of the same vehicle, with the region band
    of the first run; write ``<out>/<name>.png`` and return its path.

    labels: legend entries (default: scenario names with their status); styles: matplotlib
    line keyword arguments per run; marks: extra vertical lines (time in s, label), e.g. the
    current's onset; title: the figure's title (default: `name`).
    """
    if not results:
        raise ValueError("plot_comparison needs at least one result")
    n = results[0].scenario.n_dof
    if any(r.scenario.n_dof != n for r in results):
        raise ValueError("plot_comparison: every result must have the same number of DOF")
    fig = _figure((10.0, 7.0) if n == 6 else (7.0, 3.8))
    axes = _z1_axes(fig, n)
    eps = _region(results[0])
    names = results[0].dof_names
    for i, ax in enumerate(axes):
        _draw_band(ax, float(eps[i]), _t_transient(results[0]))
        for tm, _lab in marks:
            ax.axvline(tm, color="C3", lw=0.8, ls="-.", alpha=0.7)
        ax.set_ylabel(f"$z_1$ {names[i]} ({_UNITS[names[i]]})", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for k, r in enumerate(results):
        t = r.t
        s = _stride(len(t))
        style = {"color": f"C{k % 10}", "lw": 1.0}
        if styles is not None and k < len(styles):
            style.update(styles[k])
        label = (labels[k] if labels is not None and k < len(labels)
                 else f"{r.scenario.name} ({_status_text(r)})")
        for i, ax in enumerate(axes):
            ax.plot(t[::s], r.z1[::s, i], label=label if i == 0 else None, **style)
    for ax in axes[-1:] + (axes[2:3] if n == 6 else []):
        ax.set_xlabel("t (s)")
    handles, labs = axes[0].get_legend_handles_labels()
    for tm, lab in marks:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color="C3", lw=0.8, ls="-.", alpha=0.7))
        labs.append(f"{lab} ({tm:g} s)")
    _figure_legend(fig, axes[0], handles, labs)
    fig.suptitle(title or name, fontsize=10)
    return _save(fig, Path(out) / f"{name}.png")


__all__ = ["DPI", "FIGURE_KINDS", "PAPER_KINDS", "figure_current", "figure_error",
           "figure_fault", "figure_path", "figure_state", "figure_thrust", "figure_z1", "figures",
           "plot_comparison", "plot_result", "thruster_label", "using_pyplot"]
