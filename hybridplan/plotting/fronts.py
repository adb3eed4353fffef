"""Figures of fronts: the front and its selection, the refinement, memberships, gaps, history
(Zhang & Shi 2021, Figs. 4-8)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .._validation import as_float_array
from ..errors import InvalidInput
from ..optimize.cmopso import History
from ..optimize.front import Front
from ..optimize.pareto import relative_gaps
from ..optimize.shape.front import Family
from ._common import DEG_UNITS, SI_UNITS, angle_factor, check_front, check_selected, figure

if TYPE_CHECKING:  # only for annotations; never imported at run time by this module's import
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..result import PlanResult


def _extra_fronts(reference: object, labels: Sequence[str] | None) -> list[tuple[np.ndarray, str]]:
    """Normalise ``reference`` to a list of ``((k, 2) objectives, label)``."""
    if reference is None:
        if labels is not None:
            raise InvalidInput("labels were given but reference is None; pass the fronts to label")
        return []
    if isinstance(reference, np.ndarray):
        items: list = [reference]
    elif isinstance(reference, Sequence) and not isinstance(reference, str):
        items = list(reference)
    else:
        raise InvalidInput(
            "reference must be a (k, 2) array or a sequence of (k, 2) arrays or of "
            f"(objectives, label) pairs, got {type(reference).__name__}"
        )
    if labels is not None and len(labels) != len(items):
        raise InvalidInput(
            f"labels must have one entry per reference front ({len(items)}) but has {len(labels)}"
        )
    out = []
    for i, item in enumerate(items):
        if isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str):
            objectives, label = item
        else:
            objectives, label = item, f"reference {i + 1}" if len(items) > 1 else "reference"
        if labels is not None:
            label = labels[i]
        out.append((as_float_array(f"reference[{i}]", objectives, (None, 2)), str(label)))
    return out


def _mark_selected(ax, x: float, y: float, label: str) -> None:
    """The selected member as a large star (one style for every figure)."""
    ax.plot([x], [y], "*", ms=16, color="C3", mec="k", zorder=5, gid="selected", label=label)


def _label_front_axes(ax, unit: str, title: str) -> None:
    """Axis labels (S1 in s, S2 in ``unit``), title, grid and legend of a front figure."""
    ax.set_xlabel("S1: duration T (s)")
    ax.set_ylabel(f"S2: jerk index ({unit})")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")


def plot_front(
    front: Front,
    selected: int | None = None,
    deg: bool = True,
    reference: object | None = None,
    labels: Sequence[str] | None = None,
    label: str = "front",
    title: str = "Pareto front of time-jerk optimisation",
) -> Figure:
    """The Pareto front, duration against jerk index (paper Fig. 4).

    Parameters
    ----------
    front : Front
        Objectives ``(m, 2)`` in s and rad/s^3. Infeasible members are drawn as grey crosses.
    selected : int, optional
        Index (0-based) of the member to highlight, e.g. ``PlanResult.selected``.
    deg : bool
        Show the jerk index in deg/s^3 instead of rad/s^3.
    reference : (k, 2) array_like, or sequence of arrays or of ``(objectives, label)`` pairs
        Extra fronts (s, rad/s^3) to overlay, e.g. a reference front or another run's front.
    labels : sequence of str, optional
        Labels of the extra fronts, one per entry of ``reference`` (overrides pair labels).
    label : str
        Legend label of ``front``, followed by its number of feasible members.
    title : str
        Axes title.
    """
    front = check_front(front)
    sel = check_selected(selected, len(front))
    extras = _extra_fronts(reference, labels)
    k = angle_factor(deg)
    unit = DEG_UNITS[3] if deg else SI_UNITS[3]

    fig = figure()
    ax = fig.add_subplot()
    F = front.objectives
    ok = front.violation == 0
    ax.plot(
        F[ok, 0],
        F[ok, 1] * k,
        "o-",
        ms=4,
        lw=1,
        color="C0",
        gid="front",
        label=f"{label} ({int(ok.sum())} feasible members)",
    )
    if np.any(~ok):
        ax.plot(
            F[~ok, 0],
            F[~ok, 1] * k,
            "x",
            color="0.6",
            gid="front",
            label=f"infeasible ({int((~ok).sum())})",
        )
    markers = "sD^v<>"
    for i, (objectives, extra_label) in enumerate(extras):
        order = np.argsort(objectives[:, 0], kind="stable")
        ax.plot(
            objectives[order, 0],
            objectives[order, 1] * k,
            markers[i % len(markers)] + "--",
            ms=4,
            lw=1,
            color=f"C{(i + 2) % 10}",
            gid="extra-front",
            label=extra_label,
        )
    if sel is not None:
        t, s2 = F[sel, 0], F[sel, 1] * k
        mark = f"selected: member {sel} (T = {t:.3f} s, S2 = {s2:.4g} {unit})"
        _mark_selected(ax, t, s2, mark)
    _label_front_axes(ax, unit, title)
    return fig


def plot_refinement(result: PlanResult, title: str | None = None) -> Figure:
    """The refined front of a :class:`PlanResult` planned with refinement, the swarm's feasible
    members overlaid (what the Ipopt stage changed)."""
    swarm = getattr(result, "swarm_front", None)
    if not isinstance(swarm, Front):
        raise InvalidInput(
            "expected a PlanResult planned with refine='selected' or 'all' (swarm_front set), "
            f"got {type(result).__name__} without a swarm front"
        )
    return plot_front(
        result.front,
        result.selected,
        reference=[(swarm.objectives[swarm.violation == 0], "swarm front (before refinement)")],
        label="hybrid front, refined",
        title=title or "Pareto front before and after the Ipopt refinement",
    )


def plot_shape_front(result: PlanResult, deg: bool = True, title: str | None = None) -> Figure:
    """The front of both families of a plan with shape freedom: the paper family's front (its
    feasible members, as planned) and the front of both families, its members coloured by
    family, the selected one starred."""
    shape = getattr(result, "shape", None)
    if shape is None:
        raise InvalidInput(
            "expected a PlanResult planned with shape freedom (PlannerConfig(shape=...)), got "
            f"{type(result).__name__} without a shape front"
        )
    k = angle_factor(deg)
    unit = DEG_UNITS[3] if deg else SI_UNITS[3]
    fig = figure()
    ax = fig.add_subplot()
    paper = result.front
    ok = paper.violation == 0
    if ok.any():
        ax.plot(
            paper.objectives[ok, 0],
            paper.objectives[ok, 1] * k,
            "s--",
            ms=3,
            lw=0.8,
            color="0.55",
            gid="extra-front",
            label=f"paper family alone ({int(ok.sum())} members, T >= "
            f"{paper.objectives[ok, 0].min():.3f} s)",
        )
    F = shape.objectives
    feasible = shape.violation == 0
    ax.plot(F[feasible, 0], F[feasible, 1] * k, "-", lw=1, color="C0", gid="front")
    for family, color in ((Family.PAPER, "C2"), (Family.JERK_STEP, "C0")):
        mine = feasible & np.array([f is family for f in shape.family], bool)
        if mine.any():
            ax.plot(
                F[mine, 0],
                F[mine, 1] * k,
                "o",
                ms=4,
                color=color,
                gid="front",
                label=f"both families: {family.value} ({int(mine.sum())})",
            )
    if feasible[shape.selected]:
        t, s2 = F[shape.selected, 0], F[shape.selected, 1] * k
        family = shape.family[shape.selected].value
        _mark_selected(ax, t, s2, f"selected: {family} (T = {t:.3f} s, S2 = {s2:.4g} {unit})")
    _label_front_axes(ax, unit, title or "Pareto front with shape freedom")
    return fig


def plot_membership(front: Front, selected: int | None = None) -> Figure:
    """Normalised fuzzy membership of eq. (19) per member (paper Fig. 5).

    Members are numbered from 0 in order of increasing duration, as ``PlanResult.selected``,
    result.json and every message number them (the paper counts from 1); infeasible members
    (membership ``nan``) leave gaps.
    """
    front = check_front(front)
    m = len(front)
    sel = check_selected(selected, m)
    fig = figure()
    ax = fig.add_subplot()
    # Members are numbered from 0, as PlanResult.selected and result.json number them.
    number = np.arange(m)
    ax.plot(
        number,
        front.membership,
        "o-",
        ms=3,
        lw=1,
        color="C0",
        gid="membership",
        label="membership u(j)",
    )
    if sel is not None:
        u = front.membership[sel]
        _mark_selected(ax, sel, u, f"selected: member {sel} (u = {u:.3f})")
    ax.set_xlabel("member j (sorted by duration, from 0)")
    ax.set_ylabel("normalised fuzzy membership u(j) (-)")
    ax.set_title("Fuzzy membership of each member of the Pareto front")
    ax.set_xlim(-1, m)
    ax.set_ylim(-0.05, 1.1)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower center")
    return fig


def plot_relative_gaps(front: Front, deg: bool = True) -> Figure:
    """Relative gap ``(d_i - dbar) / dbar`` between consecutive feasible members (paper Fig. 6).

    ``d_i`` is the Euclidean distance between members ``i`` and ``i + 1`` in (s, jerk unit), so
    the picture depends on the jerk unit: ``deg=True`` measures it in deg/s^3 as the paper does.
    """
    front = check_front(front)
    F = front.objectives[front.violation == 0].copy()
    F[:, 1] *= angle_factor(deg)
    gaps = relative_gaps(F)
    unit = "s, deg/s$^3$" if deg else "s, rad/s$^3$"
    fig = figure()
    ax = fig.add_subplot()
    number = np.arange(1, gaps.shape[0] + 1)
    ax.axhline(0.0, color="k", lw=0.8, gid="zero")
    ax.vlines(number, 0.0, gaps, color="C0", lw=1.5)
    ax.plot(
        number,
        gaps,
        "o",
        ms=4,
        color="C0",
        gid="relative-gap",
        label=f"{gaps.shape[0]} gaps between {F.shape[0]} feasible members",
    )
    ax.set_xlabel("gap i (between members i and i + 1, sorted by duration)")
    ax.set_ylabel(r"$(d_i - \bar d)\,/\,\bar d$ (-)")
    ax.set_title(f"Relative distance between consecutive members ({unit})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


def plot_history(history: History, deg: bool = True) -> Figure:
    """Convergence of the swarm: repository size, feasible fraction and hypervolume per iteration.

    Iteration 0 is the initial population. The hypervolume is that of the repository's feasible
    members (s·rad/s^3, shown in s·deg/s^3 when ``deg``).
    """
    if not isinstance(history, History):
        raise InvalidInput(f"history must be a hybridplan.History, got {type(history).__name__}")
    k = angle_factor(deg)
    it = np.arange(history.archive_size.shape[0])
    fig = figure(8.0, 7.0)
    axes: list[Axes] = list(fig.subplots(3, 1, sharex=True))
    series = (
        (history.archive_size, "repository size (members)", "C0"),
        (100.0 * history.feasible_fraction, "feasible particles (% of swarm)", "C2"),
        (history.hypervolume * k, f"hypervolume (s·{'deg' if deg else 'rad'}/s$^3$)", "C3"),
    )
    for ax, (y, label, color) in zip(axes, series):
        ax.plot(it, y, "o-", ms=3, lw=1.2, color=color, gid="history")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[1].set_ylim(-5, 105)
    axes[-1].set_xlabel("iteration (0 = initial population)")
    axes[0].set_title("Swarm convergence")
    return fig
