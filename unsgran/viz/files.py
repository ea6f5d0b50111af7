"""Atomic writes of pictures and videos (the temporary file keeps the extension)."""

from __future__ import annotations

from pathlib import Path

from unsgran.io.export_files import atomic_with_suffix

__all__ = ["atomic_with_suffix", "save_figure"]


def save_figure(fig, path: str | Path, dpi: int = 150) -> Path:
    """``fig.savefig`` atomically; returns the path."""
    final = Path(path)
    with atomic_with_suffix(final) as temporary:
        fig.savefig(temporary, dpi=dpi, bbox_inches="tight")
    return final
