"""Pictures of results: pyvista 3-D renders and animations (render), matplotlib maps (maps)."""
