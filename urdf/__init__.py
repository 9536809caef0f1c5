"""Bundled URDF files and rig data (the repository's urdf/ folder)."""
