"""Scenes: plain data describing one image, with validation, JSON I/O and a content hash."""

from .fields import SceneError
from .io import dumps_scene, load_scene, save_scene, scene_from_dict, scene_hash, scene_schema, scene_to_dict
from .model import (DRAW_MODES, FORMAT_VERSION, IDENTITY, LINE_MODES, TRIANGLE_MODES, ColorMaterial, Draw, Light,
                    Lighting, Material, Scene)

__all__ = ["SceneError", "Scene", "Draw", "Light", "Lighting", "Material", "ColorMaterial", "IDENTITY",
           "DRAW_MODES", "LINE_MODES", "TRIANGLE_MODES", "FORMAT_VERSION", "load_scene", "save_scene",
           "scene_from_dict", "scene_to_dict", "dumps_scene", "scene_hash", "scene_schema"]
