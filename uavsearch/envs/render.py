"""Pictures of a game: the :class:`Renderer` behind ``SearchParallelEnv.render()``, and helpers that write episodes
as an animated GIF or a PNG strip.

Units: positions and radii in km (x east, y north from the south-west corner of the W x H km sea area), time in
minutes. Frames are ``(H_px, W_px, 3)`` uint8 RGB arrays (the same size for every frame of one renderer).

matplotlib is imported lazily: ``rgb_array`` draws on a private ``matplotlib.figure.Figure`` with the Agg canvas and
never touches pyplot's global state; only ``human`` opens a pyplot window. Artists are built once and updated in
place between frames.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

FIG_SIZE_IN = (10.0, 4.6)
DPI = 80  # 800 x 368 px frames
_UAV_COLOR = "tab:red"
_HELI_COLOR = "tab:orange"
_BUOY_COLOR = "tab:purple"
_UUV_COLOR = "yellow"
_PROTECT_COLOR = "tab:green"


class Renderer:
    """Draws the current state of a :class:`uavsearch.envs.parallel.SearchParallelEnv`.

    Main panel: the belief map ``env.game.belief(env.model)`` (shape (nx, ny), [i, j] = x cell i, y cell j), colour
    scale 0 .. its current maximum; the Red units (UAVs ``^`` red, helicopters ``s`` orange) with their trails from
    ``env.trails``; deployed sonar buoys with their detection circle (``helicopter.buoy.radius_km``); the datum; the
    protected point and its radius (interception); the true UUV position and trail (yellow star, dashed: ground truth
    the Red team does not see). Side panel: the pheromone map (visited ground, 0 .. 1) with the unit positions, and a
    legend with fuel, buoys and torpedoes left. The title holds scenario, level, elapsed minutes and the
    detected / localized / neutralized flags.

    :param env: the env to draw; read at every :meth:`draw`, never changed
    """

    def __init__(self, env):
        self.env = env
        self._fig = None
        self._canvas = None
        self._mode = None
        self._a: dict = {}
        self._circles: list = []
        self._map_axes: tuple = ()
        self._background = None

    # -- public ---------------------------------------------------------------------------------------------------
    def draw(self, mode: str = "rgb_array"):
        """Draw the current state.

        :param mode: ``"rgb_array"``: return the frame, an (H_px, W_px, 3) uint8 array (800 x 368 px by default);
            ``"human"``: show it in a matplotlib window, wait ``1 / render_fps`` s (``plt.pause``) and return None
        """
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"render mode {mode!r} is not allowed; allowed: 'rgb_array', 'human'")
        if self.env.game is None:
            raise RuntimeError("render() called before reset()")
        if mode != self._mode or not self._alive():
            self._build(mode)
        self._update()
        if mode == "human":
            import matplotlib.pyplot as plt

            self._fig.canvas.draw_idle()
            plt.figure(self._fig.number)  # plt.pause updates the active figure: make it ours
            plt.pause(1.0 / float(self.env.metadata.get("render_fps", 4)))
            return None
        self._blit()
        return np.asarray(self._canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Close the window (human) and drop the figure."""
        if self._fig is not None and self._mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = self._canvas = self._mode = None
        self._a = {}
        self._circles = []
        self._background = None

    # -- building -------------------------------------------------------------------------------------------------
    def _alive(self) -> bool:
        if self._fig is None:
            return False
        if self._mode == "human":
            import matplotlib.pyplot as plt

            return plt.fignum_exists(self._fig.number)
        return True

    def _build(self, mode: str) -> None:
        self.close()
        if mode == "human":
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=FIG_SIZE_IN, dpi=DPI)
            canvas = fig.canvas
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=FIG_SIZE_IN, dpi=DPI)
            canvas = FigureCanvasAgg(fig)
        self._fig, self._canvas, self._mode = fig, canvas, mode
        self._populate(fig)
        if mode == "rgb_array":  # blitting: ticks, labels and legend (most of the cost) are drawn once
            for art in self._dynamic():
                art.set_animated(True)
            canvas.draw()
            self._background = canvas.copy_from_bbox(fig.bbox)

    def _dynamic(self) -> list:
        """The artists redrawn every frame, in drawing order: everything inside the map panels (the images cover
        the static background there), their frames, and the texts that change."""
        arts = []
        for ax in self._map_axes:
            inside = list(ax.images) + list(ax.lines) + list(ax.patches)
            arts += sorted(inside, key=lambda art: art.get_zorder()) + list(ax.spines.values())
        return arts + [self._a["title"], self._a["belief_title"], self._a["status"]]

    def _blit(self) -> None:
        canvas = self._canvas
        canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for art in self._dynamic():
            art.draw(renderer)

    def _populate(self, fig) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle

        env = self.env
        sc, m = env.scenario, env.model
        W, H = sc.width_km, sc.height_km
        extent = [0.0, W, 0.0, H]
        gs = fig.add_gridspec(2, 2, width_ratios=[3.0, 1.1], height_ratios=[1.0, 1.35], left=0.05, right=0.99,
                              bottom=0.09, top=0.86, wspace=0.12, hspace=0.25)
        ax = fig.add_subplot(gs[:, 0])
        axp = fig.add_subplot(gs[0, 1])
        axl = fig.add_subplot(gs[1, 1])
        axl.set_axis_off()
        self._map_axes = (ax, axp)
        a = self._a
        blank = np.zeros((m.ny, m.nx), dtype=np.float32)
        a["belief"] = ax.imshow(blank, origin="lower", extent=extent, cmap="Blues", vmin=0.0, vmax=1.0,
                                interpolation="nearest", aspect="equal")
        ax.set_xlim(0.0, W)
        ax.set_ylim(0.0, H)
        ax.set_xlabel("x (km, east)", fontsize=8)
        ax.set_ylabel("y (km, north)", fontsize=8)
        ax.tick_params(labelsize=7)
        a["belief_title"] = ax.set_title("", fontsize=8)
        a["pher"] = axp.imshow(blank, origin="lower", extent=extent, cmap="Greens", vmin=0.0, vmax=1.0,
                               interpolation="nearest", aspect="equal")
        axp.set_xlim(0.0, W)
        axp.set_ylim(0.0, H)
        axp.set_title("pheromone (searched ground, 0..1)", fontsize=7)
        axp.tick_params(labelsize=6)
        nu, n = sc.n_uavs, sc.n_uavs + sc.n_helicopters
        a["trails"] = [ax.plot([], [], "-", lw=1.0, alpha=0.7, color=_UAV_COLOR if k < nu else _HELI_COLOR)[0]
                       for k in range(n)]
        a["uav"] = ax.plot([], [], "^", ms=8, mfc=_UAV_COLOR, mec="k", mew=0.6, ls="none", label="UAV")[0]
        a["heli"] = ax.plot([], [], "s", ms=8, mfc=_HELI_COLOR, mec="k", mew=0.6, ls="none", label="helicopter")[0]
        a["p_uav"] = axp.plot([], [], "^", ms=4, mfc=_UAV_COLOR, mec="k", mew=0.3, ls="none")[0]
        a["p_heli"] = axp.plot([], [], "s", ms=4, mfc=_HELI_COLOR, mec="k", mew=0.3, ls="none")[0]
        a["buoys"] = ax.plot([], [], "o", ms=4, mfc=_BUOY_COLOR, mec="k", mew=0.4, ls="none", label="sonar buoy")[0]
        self._buoy_ax = ax
        self._buoy_r = sc.helicopter.buoy.radius_km
        datum = ax.plot([sc.datum_km[0]], [sc.datum_km[1]], "+", ms=9, color="0.35", mew=1.2, ls="none",
                        label="datum (intelligence)")[0]
        handles = [a["uav"], a["heli"], a["buoys"],
                   Line2D([], [], ls="-", color=_BUOY_COLOR, lw=0.8, label=f"buoy range {self._buoy_r:g} km"), datum]
        if sc.protected_point_km is not None:
            px, py = sc.protected_point_km
            ax.add_patch(Circle((px, py), sc.protect_radius_km, fill=False, ls="--", lw=1.0, ec=_PROTECT_COLOR))
            handles.append(ax.plot([px], [py], "X", ms=9, mfc=_PROTECT_COLOR, mec="k", mew=0.6, ls="none",
                                   label="protected point")[0])
        a["uuv_trail"] = ax.plot([], [], "--", lw=1.0, color="k", alpha=0.8)[0]
        a["uuv"] = ax.plot([], [], "*", ms=13, mfc=_UUV_COLOR, mec="k", mew=0.8, ls="none",
                           label="UUV (ground truth)")[0]
        handles.append(a["uuv"])
        handles.append(Line2D([], [], ls="--", color="k", lw=1.0, label="UUV track (truth)"))
        axl.legend(handles=handles, loc="upper left", fontsize=7, frameon=False, borderaxespad=0.0)
        a["status"] = axl.text(0.0, 0.0, "", transform=axl.transAxes, fontsize=7, va="bottom", ha="left",
                               family="monospace")
        a["title"] = fig.suptitle("", fontsize=10, y=0.975)

    # -- per frame ------------------------------------------------------------------------------------------------
    def _update(self) -> None:
        from matplotlib.patches import Circle

        env, a = self.env, self._a
        sc, m, g = env.scenario, env.model, env.game
        nu = sc.n_uavs
        belief = g.belief(m)
        bmax = float(belief.max())
        a["belief"].set_data(belief.T)
        a["belief"].set_clim(0.0, bmax if bmax > 0.0 else 1.0)
        a["belief_title"].set_text(f"belief P(UUV in cell), colour scale 0 .. max = {bmax:.2e}")
        a["pher"].set_data(g.pheromone(m).T)
        trails = env.trails
        if trails:
            red = np.stack([t[0] for t in trails])  # (T, n, 2) km
            uuv = np.asarray([t[1] for t in trails], dtype=np.float64)  # (T, 2) km
        else:
            red = g.red_pos[None]
            uuv = np.array([[g.uuv.x, g.uuv.y]])
        for k, line in enumerate(a["trails"]):
            line.set_data(red[:, k, 0], red[:, k, 1])
        pos = g.red_pos
        a["uav"].set_data(pos[:nu, 0], pos[:nu, 1])
        a["heli"].set_data(pos[nu:, 0], pos[nu:, 1])
        a["p_uav"].set_data(pos[:nu, 0], pos[:nu, 1])
        a["p_heli"].set_data(pos[nu:, 0], pos[nu:, 1])
        a["uuv_trail"].set_data(uuv[:, 0], uuv[:, 1])
        a["uuv"].set_data([g.uuv.x], [g.uuv.y])
        bx = [b.x for b in g.buoys]
        by = [b.y for b in g.buoys]
        a["buoys"].set_data(bx, by)
        while len(self._circles) > len(g.buoys):  # a new episode
            self._circles.pop().remove()
        for k in range(len(self._circles), len(g.buoys)):
            c = Circle((bx[k], by[k]), self._buoy_r, fill=False, lw=0.8, ec=_BUOY_COLOR)
            c.set_animated(self._mode == "rgb_array")
            self._buoy_ax.add_patch(c)
            self._circles.append(c)
        for c, x, y in zip(self._circles, bx, by):
            c.center = (x, y)
        t_min = g.t * sc.step_min
        flags = "  ".join(f"{name} {'YES' if val else 'no'}" for name, val in
                          (("detected", g.detected), ("localized", g.localized), ("neutralized", g.neutralized)))
        extra = "  FAILED (UUV reached the protected point)" if g.failed else ""
        a["title"].set_text(f"{sc.name} (mode {sc.mode}, level {sc.level})   t = {t_min:.1f} / {sc.t_max_min:g} min"
                            f"\n{flags}{extra}")
        lines = ["fuel " + " ".join(f"{agent.replace('helicopter', 'heli')} {100 * e:3.0f}%"
                                    for agent, e in zip(env.possible_agents, g.energy))]
        if sc.n_helicopters:
            lines.append(f"buoys left {int(g.buoys_left.sum())}/{sc.helicopter.sonar_buoys * sc.n_helicopters}  "
                         f"torpedoes left {int(g.torpedoes_left.sum())}/{sc.helicopter.torpedoes * sc.n_helicopters}")
        a["status"].set_text("\n".join(_wrap(lines, 44)))


def _wrap(lines: list[str], width: int) -> list[str]:
    out = []
    for line in lines:
        words, cur = line.split(" "), ""
        for w in words:
            if cur and len(cur) + 1 + len(w) > width:
                out.append(cur)
                cur = w
            else:
                cur = f"{cur} {w}" if cur else w
        out.append(cur)
    return out


# -- episode files ------------------------------------------------------------------------------------------------
def _check_frames(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
    if len(frames) == 0:
        raise ValueError("no frames to write")
    out = []
    for k, f in enumerate(frames):
        arr = np.asarray(f)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
            raise ValueError(f"frame {k} has shape {arr.shape} and dtype {arr.dtype}; expected (H, W, 3) uint8")
        if arr.shape != np.asarray(frames[0]).shape:
            raise ValueError(f"frame {k} has shape {arr.shape}, frame 0 has {np.asarray(frames[0]).shape}")
        out.append(arr)
    return out


def write_gif(frames: Sequence[np.ndarray], path, fps: float = 4) -> Path:
    """Write an animated GIF (looping) with Pillow.

    :param frames: (H, W, 3) uint8 RGB arrays, all the same shape
    :param path: the .gif file to write
    :param fps: frames per second (each frame shows 1000 / fps ms)
    :return: the path written
    """
    from PIL import Image

    arrs = _check_frames(frames)
    images = [Image.fromarray(f) for f in arrs]
    path = Path(path)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=max(1, round(1000 / fps)),
                   loop=0, optimize=False)
    return path


def write_strip(frames: Sequence[np.ndarray], path, n: int = 6, gap_px: int = 4) -> Path:
    """Write a PNG of ``n`` evenly spaced frames side by side (first and last included), with Pillow.

    :param frames: (H, W, 3) uint8 RGB arrays, all the same shape
    :param path: the .png file to write
    :param n: frames in the strip (fewer if there are fewer frames)
    :param gap_px: white pixels between frames
    :return: the path written; the image is H x (k W + (k - 1) gap_px) pixels for k frames
    """
    from PIL import Image

    arrs = _check_frames(frames)
    if n < 1:
        raise ValueError(f"n = {n} must be at least 1")
    idx = sorted(set(np.linspace(0, len(arrs) - 1, min(n, len(arrs))).round().astype(int).tolist()))
    h = arrs[0].shape[0]
    gap = np.full((h, gap_px, 3), 255, dtype=np.uint8)
    parts = []
    for k, i in enumerate(idx):
        if k:
            parts.append(gap)
        parts.append(arrs[i])
    path = Path(path)
    Image.fromarray(np.concatenate(parts, axis=1)).save(path, format="PNG")
    return path
