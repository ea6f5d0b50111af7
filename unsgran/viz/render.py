"""Off-screen 3-D pictures and animations of a result with pyvista: the flow over hillshaded terrain.

The terrain is the mesh surface (grey, shaded by the light from the north-west), set in
the run's DEM around it when the result names one; the flow is drawn on the cells where
``h >= threshold``, lifted to the flow surface (bed + h along the normal, times the
vertical exaggeration), coloured by thickness. The camera stands downstream of the
deposit, looking back up the path (from the movement of the centre of mass), unless an
azimuth is given.

Rendering needs no display: pyvista runs off screen, through VTK's EGL window (Mesa's
software renderer is enough) when no X display is set.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.case import ANIMATIONS, default_of
from unsgran.errors import CaseError
from unsgran.io.export import default_threshold
from unsgran.viz.files import atomic_with_suffix
from unsgran.viz.maps import context_dem, hillshade, light_vector, peak_maps

WINDOW = (1280, 720)  # multiples of 16, as H.264 wants
MAX_FRAMES = 150
FPS = 10


def _pyvista():
    if not os.environ.get("DISPLAY"):
        # Without X, VTK would first try an X window and warn; go straight to EGL.
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


def _node_values(n_node: int, faces: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Mean of the adjacent face values at each node."""
    total = np.bincount(faces.ravel(), np.repeat(values, 3), n_node)
    count = np.bincount(faces.ravel(), minlength=n_node)
    return total / np.maximum(count, 1)


class Scene:
    """The terrain, the camera and an updatable flow layer of one result."""

    def __init__(
        self,
        ds: xr.Dataset,
        threshold: float,
        exaggeration: float = 1.0,
        azimuth_deg: float | None = None,
        elevation_deg: float = 35.0,
        window: tuple[int, int] = WINDOW,
    ):
        pv = _pyvista()
        self.pv, self.ds, self.threshold, self.exaggeration = pv, ds, threshold, exaggeration
        x, y, z = (ds[f"mesh2d_node_{a}"].values for a in "xyz")
        self.faces = ds["mesh2d_face_nodes"].values.astype(np.int64)
        self.z0 = float(np.median(z))
        self.points = np.column_stack([x, y, (z - self.z0) * exaggeration])
        cells = np.column_stack([np.full(len(self.faces), 3), self.faces]).ravel()
        self.surface = pv.PolyData(self.points, cells)
        self.normals = _upward_node_normals(self.points, self.faces)
        self.h_top = float(max(ds["h_max"].max(), threshold))
        self.span = float(max(np.ptp(x), np.ptp(y)))
        # No multi-sampling: it costs more than the rest of a frame on a software renderer.
        theme = pv.themes.DocumentTheme()
        theme.multi_samples = 1
        self.plotter = pv.Plotter(off_screen=True, window_size=list(window), theme=theme)
        self.plotter.set_background("white", top="#cfe3f5")
        self._add_terrain()
        self._flow_actor = self._label = None
        self._set_camera(azimuth_deg, elevation_deg)

    def _add_terrain(self) -> None:
        pv = self.pv
        shade = np.clip(self.normals @ light_vector(), 0.0, 1.0)
        self.surface.point_data["shade"] = 0.25 + 0.75 * shade
        self.plotter.add_mesh(
            self.surface,
            scalars="shade",
            cmap="gray",
            clim=(0, 1),
            show_scalar_bar=False,
            smooth_shading=True,
            lighting=False,
        )
        dem = context_dem(self.ds)
        if dem is None:
            return
        step = max(1, int(math.ceil(max(dem.shape) / 400)))
        values = dem.values[::step, ::step]
        xc, yc = dem.cell_centres()
        xx, yy = np.meshgrid(xc[::step], yc[::step])
        # A little below the mesh, so the domain's own (finer) surface is always on top.
        drop = 0.004 * self.span
        zz = (np.where(np.isfinite(values), values, np.nanmin(values)) - self.z0) * self.exaggeration - drop
        grid = pv.StructuredGrid(xx, yy, zz)
        grid.point_data["shade"] = (0.2 + 0.6 * hillshade(values, dem.dx * step, dem.dy * step)).ravel(
            order="F"
        )
        self.plotter.add_mesh(
            grid, scalars="shade", cmap="gray", clim=(0, 1), show_scalar_bar=False, lighting=False
        )

    def _set_camera(self, azimuth_deg: float | None, elevation_deg: float) -> None:
        ds = self.ds
        if azimuth_deg is None:
            h0, h1 = ds["h"].values[0], ds["h"].values[-1]
            cx, cy = ds["mesh2d_face_x"].values, ds["mesh2d_face_y"].values
            w0, w1 = h0 / max(h0.sum(), 1e-300), h1 / max(h1.sum(), 1e-300)
            move = np.array([w1 @ cx - w0 @ cx, w1 @ cy - w0 @ cy])
            # Stand downstream of the flow and look back up it (slightly from the side).
            azimuth = (
                math.atan2(move[1], move[0]) + math.radians(25.0) if np.hypot(*move) > 0 else -math.pi / 2
            )
        else:  # the direction the camera is seen from, counter-clockwise from +x (east)
            azimuth = math.radians(azimuth_deg)
        elevation = math.radians(elevation_deg)
        centre = np.array(self.surface.center)
        distance = 2.0 * self.span
        position = centre + distance * np.array(
            [
                math.cos(azimuth) * math.cos(elevation),
                math.sin(azimuth) * math.cos(elevation),
                math.sin(elevation),
            ]
        )
        self.plotter.camera_position = [tuple(position), tuple(centre), (0.0, 0.0, 1.0)]
        self.plotter.reset_camera()
        self.plotter.camera.zoom(1.25)

    def show_time(self, k: int) -> None:
        """Draw the flow of output ``k`` (replacing the previous one) and its time label."""
        pv, ds = self.pv, self.ds
        h = ds["h"].values[k]
        wet = h >= self.threshold
        if self._flow_actor is not None:
            self.plotter.remove_actor(self._flow_actor, render=False)
            self._flow_actor = None
        if wet.any():
            lift = _node_values(len(self.points), self.faces[wet], h[wet])
            lift = lift * self.exaggeration + 0.002 * self.span
            used = np.unique(self.faces[wet])
            points = self.points.copy()
            points[used] += self.normals[used] * lift[used, None]
            cells = np.column_stack([np.full(int(wet.sum()), 3), self.faces[wet]]).ravel()
            flow = pv.PolyData(points, cells)
            flow.cell_data["thickness [m]"] = h[wet]
            self._flow_actor = self.plotter.add_mesh(
                flow,
                scalars="thickness [m]",
                cmap="YlOrRd",
                clim=(0.0, self.h_top),
                smooth_shading=False,
                show_scalar_bar=True,
                render=False,
                scalar_bar_args=dict(
                    title="flow thickness [m]", vertical=True, position_x=0.88, position_y=0.25
                ),
            )
        label = f"t = {float(ds['time'].values[k]):.1f} s"
        if self._label is None:
            self._label = self.plotter.add_text(label, position="upper_left", font_size=14, color="black")
        else:
            self._label.SetText(2, label)  # vtkCornerAnnotation: 2 = upper left

    def screenshot(self, path: Path) -> Path:
        self.plotter.render()  # the layers were changed with render=False
        with atomic_with_suffix(path) as temporary:
            self.plotter.screenshot(str(temporary))
        return path

    def frame(self) -> np.ndarray:
        self.plotter.render()
        return np.asarray(self.plotter.screenshot(return_img=True))

    def close(self) -> None:
        self.plotter.close()


def _upward_node_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit node normals pointing up (n_z > 0)."""
    p = points[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n *= np.where(n[:, 2:3] < 0, -1.0, 1.0)
    nodes = np.zeros_like(points)
    for k in range(3):
        np.add.at(nodes, faces[:, k], n)
    return nodes / np.maximum(np.linalg.norm(nodes, axis=1, keepdims=True), 1e-300)


def default_times(times: np.ndarray, n: int = 4) -> list[float]:
    """``n`` output times spread from the start to the end of the run."""
    picks = np.unique(np.round(np.linspace(0, len(times) - 1, min(n, len(times)))).astype(int))
    return [float(times[k]) for k in picks]


def render_result(
    result: str | Path | xr.Dataset,
    out_dir: str | Path,
    times: list[float] | None = None,
    animation: str = default_of("output", "animation"),
    threshold: float | None = None,
    exaggeration: float = default_of("output", "exaggeration"),
    azimuth_deg: float | None = None,
    elevation_deg: float = 35.0,
    maps: bool = True,
) -> list[Path]:
    """Images at ``times`` (nearest output times), an animation over all outputs, peak maps.

    Returns the files written: ``flow_t<time>s.png``, ``flow.mp4`` / ``flow.gif``,
    ``maps/<field>.png``.
    """
    from unsgran._extras import require_extra
    from unsgran.io.result_file import read_result_file

    require_extra("render", "render_result")
    ds = result if isinstance(result, xr.Dataset) else read_result_file(result)
    if threshold is not None and not (math.isfinite(threshold) and threshold > 0):
        raise CaseError(
            f"--threshold / [output] threshold = {threshold!r}; expected a finite thickness > 0 [m]"
        )
    if animation not in ANIMATIONS:
        raise ValueError(f"animation must be one of {list(ANIMATIONS)}, not {animation!r}")
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    thr = default_threshold(ds) if threshold is None else threshold
    all_times = ds["time"].values
    scene = Scene(ds, thr, exaggeration, azimuth_deg, elevation_deg)
    written: list[Path] = []
    try:
        for t in times if times is not None else default_times(all_times):
            k = int(np.argmin(np.abs(all_times - t)))
            scene.show_time(k)
            written.append(scene.screenshot(folder / f"flow_t{all_times[k]:07.2f}s.png"))
        if animation != "none":
            written.append(_animate(scene, folder / f"flow.{animation}", len(all_times)))
    finally:
        scene.close()
    if maps:
        written += peak_maps(ds, folder / "maps", thr)
    return written


def _animate(scene: Scene, path: Path, n_times: int) -> Path:
    import imageio.v2 as imageio

    frames = np.unique(np.round(np.linspace(0, n_times - 1, min(n_times, MAX_FRAMES))).astype(int))
    with atomic_with_suffix(path) as temporary:
        if path.suffix == ".gif":
            writer = imageio.get_writer(temporary, format="GIF", duration=1000 / FPS, loop=0)
        else:
            writer = imageio.get_writer(temporary, format="FFMPEG", fps=FPS, codec="libx264", quality=7)
        with writer:
            for k in frames:
                scene.show_time(int(k))
                image = scene.frame()
                writer.append_data(image[::2, ::2] if path.suffix == ".gif" else image)
    return path
