"""Pictures of docs/terrain.md, made by the code from the real-terrain examples.

    python examples/terrain_figures.py

runs examples/terrain_jacksboro.toml and examples/terrain_synthetic.toml when their
results are missing, then writes docs/img/terrain_*.png (downscaled, to keep the
repository small).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from unsgran.io.ugrid import read_result  # noqa: E402
from unsgran.runner import run  # noqa: E402
from unsgran.viz.maps import add_north_arrow, add_scale_bar, context_dem, draw_background  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
WIDTH = 760  # [px] of the pictures in docs/img


def result_of(name: str) -> Path:
    out = ROOT / "out" / name
    if not (out / "result.nc").exists() or not (out / "render").is_dir():
        run(ROOT / "examples" / f"{name}.toml", out_dir=out, progress=False)
    return out


def copy_small(source: Path, target: Path, colors: int | None = None) -> None:
    """Downscale to WIDTH; with ``colors``, also reduce to a palette (line drawings)."""
    with Image.open(source) as image:
        image = image.convert("RGB")
        if image.width > WIDTH:
            image = image.resize((WIDTH, round(image.height * WIDTH / image.width)), Image.LANCZOS)
        if colors is not None:
            image = image.quantize(colors=colors)
        image.save(target, optimize=True)


def mesh_figure(out: Path, target: Path) -> None:
    """The mesh over the hillshaded DEM, with the release polygon's cells marked."""
    ds = read_result(out / "result.nc")
    x, y = ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values
    faces = ds["mesh2d_face_nodes"].values
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_background(ax, ds, context_dem(ds))
    ax.triplot(x, y, faces, lw=0.25, color="tab:blue", alpha=0.8)
    released = ds["h"].values[0] > 0
    ax.tripcolor(
        x, y, faces[released], facecolors=np.ones(released.sum()), cmap="Reds", vmin=0, vmax=1.5, alpha=0.6
    )
    span = max(np.ptp(x), np.ptp(y))
    ax.set_xlim(x.min() - 0.05 * span, x.max() + 0.05 * span)
    ax.set_ylim(y.min() - 0.05 * span, y.max() + 0.05 * span)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("x (UTM 16N) [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{len(faces)} triangles: 40 m, 20 m in the release area (red)")
    add_scale_bar(ax, span)
    add_north_arrow(ax)
    fig.savefig(target, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    jacksboro = result_of("terrain_jacksboro")
    synthetic = result_of("terrain_synthetic")
    mesh_figure(jacksboro, IMG / "terrain_mesh.png")
    copy_small(IMG / "terrain_mesh.png", IMG / "terrain_mesh.png", colors=96)
    pictures = sorted((jacksboro / "render").glob("flow_t*.png"))
    for k, picture in enumerate(pictures[1:3]):
        copy_small(picture, IMG / f"terrain_flow_{k}.png")
    for field in ("peak_thickness", "peak_speed"):
        copy_small(jacksboro / "render" / "maps" / f"{field}.png", IMG / f"terrain_{field}.png")
    synthetic_pictures = sorted((synthetic / "render").glob("flow_t*.png"))
    copy_small(synthetic_pictures[len(synthetic_pictures) // 2], IMG / "terrain_synthetic.png")
    copy_small(synthetic / "render" / "maps" / "deposit_thickness.png", IMG / "terrain_synthetic_deposit.png")
    print(*sorted(IMG.glob("terrain_*.png")), sep="\n")


if __name__ == "__main__":
    main()
