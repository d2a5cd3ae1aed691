"""Drawing the env top-down with pygame, and writing animated GIFs with Pillow.

The only module that knows about pixels (STYLE rules 8 and 9): everything it reads from the env is
in metres, seconds and radians in the world frame (x right, y up); here it becomes screen pixels
(x right, y down). pygame is imported when a :class:`Renderer` is made, never at import time, so
``acp_env`` without a ``render_mode`` never loads it; :func:`save_gif` needs only Pillow.

What a frame shows, bottom to top: the building (rooms, inaccessible rooms hatched, walls, doors,
robot-only barriers as dashed red lines, room names), planning trees (thin grey edges and node
dots), particles (one dot each, coloured by owner when ``env.annotations["particle_owners"]`` is
set, faded when their weight is below uniform), planned paths, robots (filled circles in their
colour, heading tick, id), rings around robots whose last reading was a true detection, the true
target (yellow disc), and a status bar (scenario, sim time, accessible belief mass, N, mode).

>>> env = acp_env.parallel_env("two_rooms", render_mode="rgb_array")
>>> env.reset(seed=0)
>>> frame = env.render()          # (H, W, 3) uint8
>>> save_gif([frame, ...], "episode.gif", fps=10)
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pygame

    from acp_env.env import ACPParallelEnv
    from acp_env.maps import Rect

__all__ = ["Renderer", "robot_colors", "save_gif"]

RGB = tuple[int, int, int]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# ---------------------------------------------------------------------- palette

_ROBOT_COLORS: tuple[RGB, ...] = (  # matplotlib tab10 without grey, then tab20's light shades
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
    (174, 199, 232),
    (255, 187, 120),
    (152, 223, 138),
    (255, 152, 150),
    (197, 176, 213),
    (196, 156, 148),
    (247, 182, 210),
)
OUTSIDE: RGB = (178, 182, 190)  # beyond the building
FLOOR: RGB = (244, 243, 238)  # accessible rooms and doors
FLOOR_CLOSED: RGB = (222, 216, 230)  # rooms robots cannot enter
HATCH: RGB = (198, 190, 212)
WALL: RGB = (52, 54, 64)
BARRIER: RGB = (220, 50, 30)
ROOM_NAME: RGB = (95, 95, 110)
PARTICLE: RGB = (40, 40, 40)  # without owners
UNOWNED: RGB = (150, 150, 150)  # particle_owners == -1
TREE_EDGE: RGB = (165, 165, 170)
TREE_NODE: RGB = (110, 110, 118)
TARGET: RGB = (255, 214, 0)
OUTLINE: RGB = (20, 20, 20)
STATUS_BG: RGB = (36, 38, 46)
STATUS_FG: RGB = (230, 230, 235)


def robot_colors(n_robots: int) -> list[RGB]:
    """``n_robots`` distinct RGB colours, robot ``i`` gets entry ``i`` (cycled past 16)."""
    return [_ROBOT_COLORS[i % len(_ROBOT_COLORS)] for i in range(n_robots)]


# ---------------------------------------------------------------------- pixel helpers (pure)


def _dot_pixels(xy_px: FloatArray, size: int) -> tuple[IntArray, IntArray, IntArray]:
    """Pixel columns, rows and source index of ``size`` × ``size`` dots centred at ``xy_px``."""
    corner = np.floor(xy_px - 0.5 * (size - 1)).astype(np.int64)
    offsets = np.array([(i, j) for j in range(size) for i in range(size)], dtype=np.int64)
    cells = corner[:, None, :] + offsets[None, :, :]  # (N, size², 2)
    source = np.repeat(np.arange(len(xy_px), dtype=np.int64), len(offsets))
    return cells[..., 0].reshape(-1), cells[..., 1].reshape(-1), source


def _segment_pixels(starts: FloatArray, ends: FloatArray, limit: int) -> tuple[IntArray, IntArray]:
    """Pixel columns and rows on the segments ``starts`` → ``ends`` (E, 2) [px], one per pixel step.

    ``limit`` caps the samples per segment (segments far off the canvas are cut short, not
    rasterised over millions of pixels).
    """
    delta = ends - starts
    n = np.minimum(np.ceil(np.abs(delta).max(axis=1)).astype(np.int64), limit) + 1  # (E,)
    seg = np.repeat(np.arange(len(starts), dtype=np.int64), n)
    first = np.cumsum(n) - n
    t = (np.arange(int(n.sum()), dtype=np.float64) - first[seg]) / np.maximum(n[seg] - 1, 1)
    pts = starts[seg] + t[:, None] * delta[seg]
    return np.rint(pts[:, 0]).astype(np.int64), np.rint(pts[:, 1]).astype(np.int64)


def _put_pixels(
    pixels: NDArray[np.uint8],
    cols: IntArray,
    rows: IntArray,
    colors: NDArray[np.uint8],
    alpha: NDArray[np.float64] | None = None,
) -> None:
    """Write ``colors`` (K, 3) or (3,) uint8 at pixels ``cols``, ``rows`` (K,) of ``pixels``.

    ``pixels`` (W, H, 3) is a ``surfarray.pixels3d`` view; with ``alpha`` (K,) in [0, 1] the
    colours are blended over what is there. Pixels off the canvas are skipped; where a pixel is
    listed twice the last entry wins.
    """
    width, height = pixels.shape[:2]
    inside = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    if not inside.all():
        cols, rows = cols[inside], rows[inside]
        colors = colors[inside] if colors.ndim == 2 else colors
        alpha = alpha[inside] if alpha is not None else None
    if alpha is None:
        pixels[cols, rows] = colors
        return
    a = alpha[:, None]
    blended = a * colors + (1.0 - a) * pixels[cols, rows]
    pixels[cols, rows] = np.clip(np.rint(blended), 0, 255).astype(np.uint8)


# ---------------------------------------------------------------------- the renderer


class Renderer:
    """Draws one :class:`~acp_env.env.ACPParallelEnv` (made lazily by ``env.render()``).

    ``render_mode`` ``"rgb_array"``: :meth:`draw` returns an ``(H, W, 3)`` uint8 frame, drawn
    off-screen (no display needed; works with ``SDL_VIDEODRIVER=dummy``). ``"human"``: it shows the
    frame in a window, at most ``env.metadata["render_fps"]`` frames per second, and returns None.

    The scale (``pixels_per_metre``) makes the map ``env.floorplan.bounds`` about ``width`` pixels
    wide, unless it would then be more than ``max_height`` pixels tall; the canvas is at least
    ``min_width`` wide (narrow maps are centred) and has a status bar below the map.
    """

    def __init__(
        self,
        env: ACPParallelEnv,
        render_mode: str = "rgb_array",
        *,
        width: int = 1000,
        max_height: int = 720,
        min_width: int = 480,
        margin: int = 12,
        particle_size: int = 2,
    ) -> None:
        if render_mode not in ("human", "rgb_array"):
            raise ValueError(f"render_mode must be 'human' or 'rgb_array', got {render_mode!r}")
        if width < 2 * margin + 16 or max_height < 16 or margin < 0:
            raise ValueError(
                f"Renderer: width {width} px, max_height {max_height} px and margin {margin} px "
                "leave no room for the map"
            )
        if particle_size not in (1, 2, 3):
            raise ValueError(f"particle_size must be 1, 2 or 3 px, got {particle_size}")
        import pygame

        self.env = env
        self.render_mode = render_mode
        self.particle_size = particle_size
        fps = env.metadata.get("render_fps", 10)
        self.fps = float(fps) if isinstance(fps, int | float) else 10.0  # human mode cap [1/s]
        b = env.floorplan.bounds
        map_w, map_h = b.x1 - b.x0, b.y1 - b.y0  # [m]
        self.pixels_per_metre = min((width - 2 * margin) / map_w, max_height / map_h)  # [px/m]
        map_w_px = round(map_w * self.pixels_per_metre)
        map_h_px = round(map_h * self.pixels_per_metre)
        self._font = _font(14)
        self._status_font = _font(18)
        self._status_h = 26
        w = max(map_w_px + 2 * margin, min_width)
        h = map_h_px + 2 * margin + self._status_h
        self.size = (w, h)  # canvas (width, height) [px]
        self._x0 = 0.5 * (w - map_w_px)  # screen x of bounds.x0
        self._map_area = pygame.Rect(0, 0, w, h - self._status_h)
        self._y0 = float(margin)  # screen y of bounds.y1
        self._colors = robot_colors(env.n_robots)
        self._canvas = pygame.Surface(self.size, 0, 32)
        self._background = self._draw_background()
        self._room_labels = self._make_room_labels()
        self._labels = [self._text(str(i), (255, 255, 255)) for i in range(env.n_robots)]
        self._labels_dark = [self._text(str(i), OUTLINE) for i in range(env.n_robots)]
        self._clock: pygame.time.Clock | None = None
        if render_mode == "human":
            self._window()
            self._clock = pygame.time.Clock()

    # ------------------------------------------------------------------ public

    def world_to_pixels(self, points: Any) -> FloatArray:
        """(..., 2) world points [m] → (..., 2) canvas pixel coordinates (x right, y down)."""
        p = np.asarray(points, dtype=np.float64)
        b = self.env.floorplan.bounds
        s = self.pixels_per_metre
        out = np.empty_like(p)
        out[..., 0] = self._x0 + (p[..., 0] - b.x0) * s
        out[..., 1] = self._y0 + (b.y1 - p[..., 1]) * s
        return out

    def draw(self) -> NDArray[np.uint8] | None:
        """Draw the env's current state: an (H, W, 3) uint8 frame, or None in ``human`` mode."""
        import pygame

        canvas = self._canvas
        canvas.blit(self._background, (0, 0))
        canvas.set_clip(self._map_area)  # nothing but the status line over the status bar
        annotations: Mapping[str, Any] = getattr(self.env, "annotations", None) or {}
        self._draw_dots(annotations.get("trees"), annotations.get("particle_owners"))
        for label, where in self._room_labels:
            canvas.blit(label, where)
        self._draw_paths(annotations.get("paths"))
        self._draw_robots()
        self._draw_target()
        canvas.set_clip(None)
        self._draw_status()
        if self.render_mode == "human":
            window = self._window()
            pygame.event.pump()
            window.blit(canvas, (0, 0))
            pygame.display.flip()
            if self._clock is not None:
                self._clock.tick(self.fps)
            return None
        view = pygame.surfarray.pixels3d(canvas)  # (W, H, 3) view; copied out as (H, W, 3)
        frame = np.ascontiguousarray(view.transpose(1, 0, 2), dtype=np.uint8)
        del view  # unlock the surface
        return frame

    def close(self) -> None:
        """Close the window (``human``); nothing to release for ``rgb_array``."""
        if self.render_mode == "human":
            import pygame

            if pygame.display.get_init():
                pygame.display.quit()

    # ------------------------------------------------------------------ static layer

    def _rect_px(self, r: Rect) -> pygame.Rect:
        import pygame

        (left, top), (right, bottom) = self.world_to_pixels([[r.x0, r.y1], [r.x1, r.y0]])
        x0, y0, x1, y1 = round(left), round(top), round(right), round(bottom)
        return pygame.Rect(x0, y0, max(x1 - x0, 1), max(y1 - y0, 1))

    def _draw_background(self) -> pygame.Surface:
        import pygame

        fp = self.env.floorplan
        surf = pygame.Surface(self.size, 0, 32)
        surf.fill(OUTSIDE)
        for wall in fp.walls:
            surf.fill(WALL, self._rect_px(wall))
        for room, ok in zip(fp.rooms, fp.room_accessible, strict=True):
            rect = self._rect_px(room)
            surf.fill(FLOOR if ok else FLOOR_CLOSED, rect)
            if not ok:
                _hatch(surf, rect, HATCH, spacing=9)
        for door in fp.doors:
            surf.fill(FLOOR if door.robot_passable else FLOOR_CLOSED, self._rect_px(door.rect))
        for barrier in fp.barriers:
            self._draw_barrier(surf, barrier)
        surf.fill(STATUS_BG, pygame.Rect(0, self.size[1] - self._status_h, *self.size))
        return surf

    def _make_room_labels(self) -> list[tuple[pygame.Surface, pygame.Rect]]:
        """Room names, top centre of each room where they fit (drawn over the particles)."""
        import pygame

        labels = []
        if self._font is not None:
            fp = self.env.floorplan
            for name, room, ok in zip(fp.room_names, fp.rooms, fp.room_accessible, strict=True):
                text = self._font.render(name, True, ROOM_NAME)
                label = pygame.Surface((text.get_width() + 4, text.get_height() + 2), 0, 32)
                label.fill(FLOOR if ok else FLOOR_CLOSED)  # an opaque tag: legible on particles
                label.blit(text, (2, 1))
                rect = self._rect_px(room)
                if label.get_width() + 2 <= rect.width and label.get_height() + 2 <= rect.height:
                    labels.append((label, label.get_rect(midtop=(rect.centerx, rect.y + 1))))
        return labels

    def _draw_barrier(self, surf: pygame.Surface, r: Rect) -> None:
        """A dashed line along the door's opening (the long side of the door rectangle)."""
        import pygame

        rect = self._rect_px(r)
        thick = max(2, min(4, min(rect.width, rect.height) - 1))
        dash, gap = 4, 3
        if rect.height >= rect.width:  # opening along y
            x = rect.centerx - thick // 2
            for y in range(rect.top, rect.bottom, dash + gap):
                surf.fill(BARRIER, pygame.Rect(x, y, thick, min(dash, rect.bottom - y)))
        else:
            y = rect.centery - thick // 2
            for x in range(rect.left, rect.right, dash + gap):
                surf.fill(BARRIER, pygame.Rect(x, y, min(dash, rect.right - x), thick))

    # ------------------------------------------------------------------ dynamic layers

    def _draw_dots(self, trees: Any, owners: Any) -> None:
        """Tree edges and nodes, then particles, written straight into the pixel array."""
        import pygame

        pixels = pygame.surfarray.pixels3d(self._canvas)[:, : self._map_area.height]
        try:
            if isinstance(trees, Mapping):
                for nodes, parents in trees.values():
                    self._put_tree(pixels, nodes, parents)
            self._put_particles(pixels, owners)
        finally:
            del pixels  # unlock the surface

    def _put_tree(self, pixels: NDArray[np.uint8], nodes: Any, parents: Any) -> None:
        xy = np.asarray(nodes, dtype=np.float64).reshape(-1, 2)
        par = np.asarray(parents, dtype=np.int64).reshape(-1)
        if len(xy) == 0 or len(par) != len(xy):
            return
        px = self.world_to_pixels(xy)
        child = np.flatnonzero((par >= 0) & (par < len(xy)))
        ok = np.isfinite(px[child]).all(axis=1) & np.isfinite(px[par[child]]).all(axis=1)
        child = child[ok]
        if len(child):
            cols, rows = _segment_pixels(px[par[child]], px[child], limit=sum(self.size))
            _put_pixels(pixels, cols, rows, np.array(TREE_EDGE, np.uint8))
        finite = px[np.isfinite(px).all(axis=1)]
        cols, rows, _ = _dot_pixels(finite, 2)
        _put_pixels(pixels, cols, rows, np.array(TREE_NODE, np.uint8))

    def _put_particles(self, pixels: NDArray[np.uint8], owners: Any) -> None:
        belief = self.env.belief
        positions = np.asarray(belief.positions, dtype=np.float64)
        n = len(positions)
        if n == 0:
            return
        weights = np.asarray(belief.weights, dtype=np.float64)
        palette = np.array([*self._colors, UNOWNED, PARTICLE], dtype=np.uint8)
        m = len(self._colors)
        if owners is not None and np.shape(owners) == (n,):
            own = np.asarray(owners)
            if np.issubdtype(own.dtype, np.integer):
                index = np.where((own >= 0) & (own < m), own, m).astype(np.int64)
            else:
                index = np.full(n, m + 1, dtype=np.int64)
        else:
            index = np.full(n, m + 1, dtype=np.int64)
        # particles below uniform weight fade towards the floor; the heaviest are drawn last
        alpha = np.clip(weights * n, 0.25, 1.0)
        alpha[alpha > 0.99] = 1.0  # uniform weights (after resampling) need no blending
        order = np.argsort(weights, kind="stable")
        cols, rows, src = _dot_pixels(self.world_to_pixels(positions[order]), self.particle_size)
        src = order[src]
        blend = alpha[src] if np.any(alpha < 1.0) else None
        _put_pixels(pixels, cols, rows, palette[index[src]], blend)

    def _draw_paths(self, paths: Any) -> None:
        import pygame

        if not isinstance(paths, Mapping):
            return
        for agent, path in paths.items():
            xy = np.asarray(path, dtype=np.float64).reshape(-1, 2)
            xy = xy[np.isfinite(xy).all(axis=1)]
            if len(xy) == 0:
                continue
            i = self._robot_index(agent)
            color = self._colors[i] if i is not None else UNOWNED
            pts = [(float(x), float(y)) for x, y in self.world_to_pixels(xy)]
            if len(pts) >= 2:
                pygame.draw.lines(self._canvas, color, False, pts, 2)
            _disc(self._canvas, color, pts[-1], 3.5)
            _disc(self._canvas, OUTLINE, pts[-1], 3.5, 1)

    def _draw_robots(self) -> None:
        import pygame

        env = self.env
        canvas = self._canvas
        centres = self.world_to_pixels(env.robot_positions)
        headings = np.asarray(env.world.headings, dtype=np.float64)
        radius = max(env.config.robots.radius * self.pixels_per_metre, 4.0)  # [px]
        detections = np.asarray(getattr(env, "_detections", np.zeros(len(centres), bool)))
        inside = radius >= 9.0  # room for the id inside the disc
        for i, ((cx, cy), heading) in enumerate(zip(centres, headings, strict=True)):
            c = (float(cx), float(cy))
            if i < len(detections) and detections[i]:
                ring = radius + 5
                pygame.draw.circle(canvas, TARGET, c, ring + 1, 3)
                _disc(canvas, OUTLINE, c, ring + 2, 1)
            _disc(canvas, self._colors[i], c, radius)
            _disc(canvas, OUTLINE, c, radius, 1)
            u = (math.cos(heading), -math.sin(heading))  # screen y points down
            start = 0.55 * radius if inside else 0.0
            pygame.draw.line(
                canvas,
                OUTLINE,
                (c[0] + start * u[0], c[1] + start * u[1]),
                (c[0] + (radius + 3) * u[0], c[1] + (radius + 3) * u[1]),
                2,
            )
            label = self._labels[i] if inside else self._labels_dark[i]
            if label is None:
                continue
            if inside:
                canvas.blit(label, label.get_rect(center=(round(c[0]), round(c[1]))))
            else:  # above right of the disc
                canvas.blit(
                    label,
                    label.get_rect(
                        bottomleft=(round(c[0] + 0.7 * radius), round(c[1] - 0.7 * radius))
                    ),
                )

    def _draw_target(self) -> None:
        (cx, cy) = self.world_to_pixels(self.env.target_position)
        r = max(0.25 * self.pixels_per_metre, 5.0)  # a child, ~0.25 m [px]
        _disc(self._canvas, TARGET, (float(cx), float(cy)), r)
        _disc(self._canvas, OUTLINE, (float(cx), float(cy)), r, 1)

    def _draw_status(self) -> None:
        if self._status_font is None:
            return
        env = self.env
        text = (
            f"{getattr(env.config, 'name', '')}   t = {env.sim_time:7.1f} s   "
            f"accessible mass {env.belief.accessible_mass():.3f}   "
            f"N = {len(env.belief.positions)}   mode {env.config.episode.mode}"
        )
        label = self._status_font.render(text, True, STATUS_FG)
        y = self.size[1] - self._status_h + (self._status_h - label.get_height()) // 2
        self._canvas.blit(label, (8, y))

    # ------------------------------------------------------------------ helpers

    def _robot_index(self, agent: Any) -> int | None:
        agents = list(getattr(self.env, "possible_agents", []))
        if agent in agents:
            return agents.index(agent)
        if isinstance(agent, (int, np.integer)) and 0 <= agent < len(self._colors):
            return int(agent)
        return None

    def _text(self, text: str, color: RGB) -> pygame.Surface | None:
        if self._font is None:
            return None
        return self._font.render(text, True, color)

    def _window(self) -> pygame.Surface:
        """The display surface, (re)opened if it was closed (another env's ``close()``)."""
        import pygame

        try:
            if not pygame.display.get_init():
                pygame.display.init()
            window = pygame.display.get_surface()
            if window is None or window.get_size() != self.size:
                window = pygame.display.set_mode(self.size)
                name = getattr(self.env.config, "name", "")
                pygame.display.set_caption(f"{self.env.metadata.get('name', 'acp')} — {name}")
        except pygame.error as exc:
            raise RuntimeError(
                f"render_mode='human' could not open a window ({exc}); without a display use "
                "render_mode='rgb_array', or set SDL_VIDEODRIVER=dummy"
            ) from exc
        return window


def _font(size: int) -> pygame.font.Font | None:
    """pygame's default font at ``size`` px, or None where fonts are unavailable (no text)."""
    import pygame

    try:
        if not pygame.font.get_init():
            pygame.font.init()
        return pygame.font.Font(None, size)
    except Exception:  # headless builds without SDL_ttf/freetype: draw without text
        return None


def _disc(
    surf: pygame.Surface, color: RGB, centre: tuple[float, float], radius: float, width: int = 0
) -> None:
    """A circle (filled when ``width`` is 0), antialiased where pygame-ce has ``aacircle``."""
    import pygame

    draw = getattr(pygame.draw, "aacircle", pygame.draw.circle)
    draw(surf, color, centre, radius, width)


def _hatch(surf: pygame.Surface, rect: pygame.Rect, color: RGB, spacing: int) -> None:
    """Diagonal hatching (lines going up to the right) clipped to ``rect``."""
    import pygame

    old = surf.get_clip()
    surf.set_clip(rect)
    for k in range(-rect.height, rect.width, spacing):
        start = (rect.left + k, rect.bottom)
        end = (rect.left + k + rect.height, rect.top)
        pygame.draw.line(surf, color, start, end, 1)
    surf.set_clip(old)


# ---------------------------------------------------------------------- GIF


def save_gif(
    frames: Iterable[NDArray[np.uint8]], path: str | os.PathLike[str], fps: float = 10
) -> Path:
    """Write ``frames`` ((H, W, 3) uint8 each, same shape) as an animated GIF that loops forever.

    Every frame is mapped (without dithering, so lines stay crisp) to one shared palette: the
    256 most frequent colours of up to eight frames spread over the animation. Flat-colour
    drawings like the renderer's come back exact (rare antialiasing shades go to the nearest
    colour) and colours do not flicker between frames. Each frame lasts ``1/fps`` s, rounded to
    GIF's 10 ms ticks and at least 20 ms (browsers slow faster GIFs down to 10 fps). Pillow merges
    consecutive identical frames (their durations add up). Returns the path written.
    """
    from PIL import Image

    images = [np.asarray(f) for f in frames]
    if not images:
        raise ValueError(
            "save_gif: no frames to write (expected a non-empty list of (H, W, 3) "
            "uint8 arrays; was the env made with render_mode='rgb_array'?)"
        )
    shape = images[0].shape
    for k, image in enumerate(images):
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(
                f"save_gif: frame {k} must be (H, W, 3) uint8, got shape "
                f"{image.shape} dtype {image.dtype}"
            )
        if image.shape != shape:
            raise ValueError(
                f"save_gif: frame {k} has shape {image.shape}, frame 0 {shape}; all "
                "frames must have the same size"
            )
    if not fps > 0 or not math.isfinite(fps):
        raise ValueError(f"save_gif: fps must be a positive number, got {fps}")
    duration = max(20, 10 * round(100.0 / fps))  # [ms]
    picks = np.linspace(0, len(images) - 1, min(8, len(images))).round().astype(int)
    colors = _GifPalette(np.concatenate([images[i] for i in picks], axis=0))
    height, width = shape[:2]
    gif = []
    for image in images:
        frame = Image.frombytes("P", (width, height), colors.indices(image).tobytes())
        frame.putpalette(colors.flat)
        gif.append(frame)
    out = Path(path)
    gif[0].save(
        out,
        format="GIF",
        save_all=True,
        append_images=gif[1:],
        duration=duration,
        loop=0,
        optimize=False,
    )
    return out


def _pack(rgb: NDArray[np.uint8]) -> NDArray[np.uint32]:
    """(..., 3) uint8 colours → (...) uint32 ``0xRRGGBB``."""
    c = rgb.astype(np.uint32)
    return np.asarray((c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2], dtype=np.uint32)


class _GifPalette:
    """A shared GIF palette: the 256 most frequent colours of a sample of frames, and the exact
    nearest-colour map from RGB to its indices (Pillow's own palette mapping rounds colours)."""

    def __init__(self, sample: NDArray[np.uint8]) -> None:
        colors, counts = np.unique(_pack(sample).reshape(-1), return_counts=True)
        top = colors[np.argsort(counts, kind="stable")[::-1][:256]]
        top = np.concatenate([top, np.full(256 - len(top), top[0], dtype=np.uint32)])
        self.rgb = np.stack([(top >> 16) & 255, (top >> 8) & 255, top & 255], axis=1)
        self.flat = [int(v) for v in self.rgb.reshape(-1)]  # for Image.putpalette
        self._known = colors  # sorted colours of the sample and their palette index
        self._known_index = self._nearest(colors)

    def _nearest(self, packed: NDArray[np.uint32]) -> NDArray[np.uint8]:
        rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1)
        pal = self.rgb.astype(np.int64)
        out = np.empty(len(packed), dtype=np.uint8)
        for k in range(0, len(packed), 4096):  # (chunk, 256) distances at a time
            d = rgb[k : k + 4096, None, :].astype(np.int64) - pal[None, :, :]
            out[k : k + 4096] = np.argmin((d * d).sum(axis=2), axis=1)
        return out

    def indices(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """(H, W) palette indices of ``image`` (H, W, 3) uint8."""
        packed = _pack(image).reshape(-1)
        pos = np.minimum(np.searchsorted(self._known, packed), len(self._known) - 1)
        out = self._known_index[pos]
        miss = self._known[pos] != packed  # colours the sample did not have
        if miss.any():
            new, inverse = np.unique(packed[miss], return_inverse=True)
            out[miss] = self._nearest(new)[inverse]
        return out.reshape(image.shape[:2])
