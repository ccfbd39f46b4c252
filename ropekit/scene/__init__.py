"""Scene files: TOML -> Model + analysis settings + outputs (see docs/scene-format.md)."""

from .load import Analysis, Output, Probe, Scene, load_scene, scene_from_dict

__all__ = ["Analysis", "Output", "Probe", "Scene", "load_scene", "scene_from_dict"]
