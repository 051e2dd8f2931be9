"""Figures of navigation episodes: the paper's Fig. 3 style trajectory plot and a GIF.

Pedestrians are drawn in their group's colour (loners grey), the robot's path of
each planner in its own colour, starts as dots and the goal as a star.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter  # noqa: E402

from groupnav.errors import GroupnavError  # noqa: E402
from groupnav.eval.navigation import EpisodeTrace  # noqa: E402

ROBOT_COLOURS = {
    "direct": "#e6a100",
    "group-navigan": "#d62728",
    "navigan": "#9467bd",
    "sgan": "#8c564b",
    "cv": "#17becf",
}
GROUP_CMAP = plt.get_cmap("tab10")
RING_RADIUS = 0.45  # m, around a followed person: clear of the disc (radius ≤ 0.3 m)


def _group_colour(group: int) -> str:
    return "#9a9a9a" if group < 0 else matplotlib.colors.to_hex(GROUP_CMAP(group % 10))


def _walls(ax, segments: np.ndarray | None) -> None:
    if segments is not None:
        for (x0, y0), (x1, y1) in segments:
            ax.plot([x0, x1], [y0, y1], color="black", lw=1.5)


def plot_trajectories(
    traces: dict[str, EpisodeTrace], out: str | Path, segments: np.ndarray | None = None, title: str = ""
) -> Path:
    """One figure: every pedestrian of the first trace and each planner's robot path."""
    out = Path(out)
    fig, ax = plt.subplots(figsize=(9, 5))
    _walls(ax, segments)
    first = next(iter(traces.values()))
    for k in range(first.ped_xy.shape[1]):  # one line per pedestrian: a plot call each, not a hot path
        xy = first.ped_xy[:, k]
        ok = np.isfinite(xy).all(1)
        if ok.sum() < 2:
            continue
        colour = _group_colour(int(first.ped_group[k]))
        ax.plot(xy[ok, 0], xy[ok, 1], color=colour, lw=1, alpha=0.8)
        ax.plot(*xy[ok][0], "o", color=colour, ms=3)
    for name, trace in traces.items():
        colour = ROBOT_COLOURS.get(name, "black")
        ax.plot(trace.robot_xy[:, 0], trace.robot_xy[:, 1], color=colour, lw=2.5, label=f"robot: {name}")
        ax.plot(*trace.robot_xy[0], "o", color=colour, ms=7)
    ax.plot(*first.goal, "*", color="magenta", ms=16, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def animate(
    trace: EpisodeTrace,
    out: str | Path,
    waypoints: np.ndarray | None = None,
    segments: np.ndarray | None = None,
    every: int = 2,
    fps: int = 10,
    title: str = "",
    followed: list[np.ndarray] | None = None,
) -> Path:
    """A GIF (or, by the file name, an MP4) of one episode: people as discs in group colours,
    the robot, its waypoint, and rings on the tracks of the group it follows (``followed``:
    per step (K, 2), as ``EpisodeResult.followed``)."""
    out = Path(out)
    writer = _writer(out, fps)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _walls(ax, segments)
    finite = trace.ped_xy[np.isfinite(trace.ped_xy).all(-1)]
    pts = np.concatenate([finite, trace.robot_xy, trace.goal[None]])
    lo, hi = pts.min(0) - 0.5, pts.max(0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.plot(*trace.goal, "*", color="magenta", ms=14)
    colours = [_group_colour(int(g)) for g in trace.ped_group]
    people = ax.scatter([], [], s=[])  # no c: a colour-mapped empty array would draw the discs hollow
    robot = plt.Circle((0, 0), trace.robot_radius, color="#d62728")
    ax.add_patch(robot)
    (path,) = ax.plot([], [], color="#d62728", lw=1.5)
    (wp,) = ax.plot([], [], "x", color="#d62728", ms=9)
    rings = ax.scatter([], [], s=[], facecolors="none", edgecolors="#d62728", linewidths=1.5)
    label = ax.set_title(title)
    # Marker area in points² for the pedestrians' radii at this axes scale.
    scale = (ax.transData.transform((1, 0))[0] - ax.transData.transform((0, 0))[0]) * 72 / fig.dpi
    frames = range(0, len(trace.robot_xy), every)

    def draw(t: int):
        xy = trace.ped_xy[t]
        ok = np.isfinite(xy).all(1)
        people.set_offsets(xy[ok] if ok.any() else np.zeros((0, 2)))
        people.set_sizes(np.pi * (trace.ped_radius[ok] * scale) ** 2)
        people.set_color([c for c, o in zip(colours, ok) if o])
        robot.center = tuple(trace.robot_xy[t])
        path.set_data(trace.robot_xy[: t + 1, 0], trace.robot_xy[: t + 1, 1])
        if waypoints is not None and t < len(waypoints):
            wp.set_data([waypoints[t, 0]], [waypoints[t, 1]])
        ringed = followed[t] if followed is not None and t < len(followed) else np.zeros((0, 2))
        rings.set_offsets(ringed)
        rings.set_sizes(np.full(len(ringed), np.pi * (RING_RADIUS * scale) ** 2))
        label.set_text(f"{title}  t = {t * trace.dt:.1f} s" + ("  (following the ringed group)" if len(ringed) else ""))
        return people, robot, path, wp, rings, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(out, writer=writer)
    plt.close(fig)
    return out


def mp4_available() -> bool:
    """Whether ``animate`` can write MP4 (the ``[mp4]`` extra ships an ffmpeg binary)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def _writer(out: Path, fps: int):
    """GIF through Pillow; MP4 through the ffmpeg of the ``[mp4]`` extra (imageio-ffmpeg)."""
    suffix = out.suffix.lower()
    if suffix == ".gif":
        return PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not mp4_available():
            raise GroupnavError(f"{out}: MP4 needs ffmpeg: pip install 'groupnav[mp4]'")
        import imageio_ffmpeg

        plt.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    raise GroupnavError(f"{out}: expected a .gif or .mp4 file name")
