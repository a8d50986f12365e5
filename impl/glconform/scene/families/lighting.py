"""The lighting family: GL 2.1 fixed-function lighting (section 2.14.1) on tessellated surfaces with per-vertex
normals, so the lit colour varies from pixel to pixel.

Two surfaces, each 16 x 16 cells drawn as one triangle strip per row in a 64x64 viewport, seen through a
perspective frustum from 3 units away:
- "sphere": a patch of the unit sphere (longitude and latitude -50..50 degrees) bulging towards the viewer,
  normals = positions;
- "plane": the square [-1, 1]^2 in z = 0 facing the viewer, normals (0, 0, 1) unless a scene says otherwise.
Values that come out of sin/cos are quantized to 2^-20 so that every platform builds bit-identical scenes.
"""

from __future__ import annotations

import dataclasses
import functools
import math

from ..matrices import frustum, look_at, multiply, rotate, translate
from ..model import IDENTITY, ColorMaterial, Draw, Light, Lighting, Material, Scene
from ._common import num, params, pos, qmat, quantize, qvec, scene, vec_text

SIZE = 64
CELLS = 16
PROJECTION = frustum(-0.4, 0.4, -0.4, 0.4, 1.0, 10.0)
MODELVIEW = translate(0.0, 0.0, -3.0)
SHINY = Material(diffuse=(0.5, 0.5, 0.5, 1.0), specular=(0.8, 0.8, 0.8, 1.0), shininess=20.0)


def _sphere_point(u: float, v: float):
    lon, lat = math.radians(50 * u), math.radians(50 * v)
    p = qvec((math.sin(lon) * math.cos(lat), math.sin(lat), math.cos(lon) * math.cos(lat)))
    return p, p


def _plane_point(u: float, v: float):
    return (float(u), float(v), 0.0), (0.0, 0.0, 1.0)


SURFACES = {"sphere": _sphere_point, "plane": _plane_point}


def surface(name: str = "sphere", normal=None, normal_scale: float = 1.0, color=None, cells: int = CELLS,
            reverse: bool = False) -> list[Draw]:
    """One triangle strip per row of cells, counter-clockwise seen from +z (clockwise with reverse=True).
    normal: a fixed normal for every vertex; color: (u, v) -> RGBA per vertex (u, v in [-1, 1])."""
    if color is None:  # most scenes draw one of a few uncoloured surfaces: each is built once (Draws are frozen)
        return list(_uncoloured_surface(name, None if normal is None else tuple(normal), normal_scale, cells,
                                        reverse))
    return _surface_draws(name, normal, normal_scale, color, cells, reverse)


@functools.lru_cache(maxsize=None)
def _uncoloured_surface(name: str, normal, normal_scale: float, cells: int, reverse: bool) -> tuple[Draw, ...]:
    return tuple(_surface_draws(name, normal, normal_scale, None, cells, reverse))


def _surface_draws(name: str, normal, normal_scale: float, color, cells: int, reverse: bool) -> list[Draw]:
    point = SURFACES[name]
    draws = []
    for j in range(cells):
        positions, normals, colors = [], [], []
        for i in range(cells + 1):
            for jj in ((j, j + 1) if reverse else (j + 1, j)):
                u, v = -1 + 2 * i / cells, -1 + 2 * jj / cells
                p, n = point(u, v)
                n = normal if normal is not None else n
                positions.append(pos(*p))
                normals.append(tuple(float(c) * normal_scale for c in n))
                if color is not None:
                    colors.append(color(u, v))
        draws.append(Draw(mode="triangle_strip", positions=tuple(positions), normals=tuple(normals),
                          colors=tuple(colors) if color is not None else None))
    return draws


# Cleared to alpha 0: a lit fragment's alpha is its diffuse alpha (2.14.1; 1 in every scene here), so a pixel lit
# black, rightly or not, still reads as drawn and its colour is judged as shading.
CLEAR = (0.0, 0.0, 0.0, 0.0)


def _scene(id, description, lighting: Lighting, parameters, draws=None, modelview=MODELVIEW, **state) -> Scene:
    return scene(id, description, SIZE, SIZE, draws if draws is not None else surface(), parameters,
                 projection=PROJECTION, modelview=modelview, lighting=lighting, **{"clear_color": CLEAR, **state})


def _direction(azimuth: float, elevation: float = 0.0, w: float = 0.0):
    """A light position from angles in degrees: azimuth about the y axis from +z (the viewer), elevation up."""
    a, e = math.radians(azimuth), math.radians(elevation)
    return qvec((math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e))) + (w,)


def _world(light: Light, modelview=MODELVIEW) -> Light:
    """The light fixed in the world: its position was given under the scene's modelview."""
    return dataclasses.replace(light, modelview=modelview)


def ambient_scenes() -> list[Scene]:
    no_light = Light(index=0, ambient=(0.3, 0.3, 0.6, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0), specular=(0.0, 0.0, 0.0, 1.0))
    cases = {
        "model-default": (Lighting(), "no light enabled: model ambient 0.2 x material ambient 0.2"),
        "model-coloured": (Lighting(model_ambient=(0.5, 0.3, 0.1, 1.0)), "coloured light-model ambient"),
        "material-coloured": (Lighting(front_material=Material(ambient=(1.0, 0.5, 0.25, 1.0)),
                                       model_ambient=(0.6, 0.6, 0.6, 1.0)), "coloured material ambient"),
        "light-ambient": (Lighting(lights=(no_light,)), "a light with an ambient colour only"),
        "light-ambient-attenuated": (
            Lighting(lights=(_world(Light(index=0, ambient=(0.9, 0.7, 0.5, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0),
                                          specular=(0.0, 0.0, 0.0, 1.0), position=(0.5, 0.5, 0.5, 1.0),
                                          linear_attenuation=1.0, quadratic_attenuation=0.5)),)),
            "a positional light's ambient term, attenuated with distance"),
        "light-ambient-spot": (
            Lighting(lights=(_world(Light(index=0, ambient=(0.9, 0.9, 0.9, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0),
                                          specular=(0.0, 0.0, 0.0, 1.0), position=(0.0, 0.0, 2.0, 1.0),
                                          spot_cutoff=20.0)),)),
            "a spot light's ambient term, zero outside its cone"),
    }
    return [_scene(f"lighting/ambient/{name}", desc, lit, params(case=name),
                   draws=surface("plane" if "attenuated" in name or "spot" in name else "sphere"))
            for name, (lit, desc) in cases.items()]


def diffuse_scenes() -> list[Scene]:
    out = []
    for azimuth in (0, 15, 30, 45, 60, 75, 90, 120, 150, 180):
        light = Light(index=0, position=_direction(azimuth))
        out.append(_scene(f"lighting/diffuse/azimuth{azimuth}",
                          f"directional light {azimuth} degrees from the view axis about y, diffuse only",
                          Lighting(lights=(light,)), params(azimuth=azimuth, position=vec_text(light.position))))
    for elevation in (30, 60, 90):
        light = Light(index=0, position=_direction(0, elevation))
        out.append(_scene(f"lighting/diffuse/elevation{elevation}",
                          f"directional light {elevation} degrees above the view axis, diffuse only",
                          Lighting(lights=(light,)), params(elevation=elevation,
                                                            position=vec_text(light.position))))
    return out


SHININESS = (0, 1, 5, 10, 20, 50, 100, 128)
MOVED_CAMERA = qmat(look_at((0.9, 0.5, 2.7), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))


def specular_scenes() -> list[Scene]:
    out = []
    for s in SHININESS:
        material = Material(diffuse=(0.4, 0.4, 0.4, 1.0), specular=(0.9, 0.9, 0.9, 1.0), shininess=float(s))
        light = Light(index=0, position=(1.0, 1.0, 2.0, 0.0))
        for viewer, (local, mv, lights) in {
                "infinite": (False, MODELVIEW, (light,)),
                "local": (True, MODELVIEW, (light,)),
                "moved": (True, MOVED_CAMERA, (_world(light, MOVED_CAMERA),))}.items():
            out.append(_scene(f"lighting/specular/shininess{s}/{viewer}",
                              f"Blinn specular, shininess {s}, viewer {viewer}"
                              + (" (camera moved, light fixed in the world)" if viewer == "moved" else ""),
                              Lighting(lights=lights, front_material=material, local_viewer=local),
                              params(shininess=s, viewer=viewer, local_viewer=local), modelview=mv))
    return out


def direction_scenes() -> list[Scene]:
    out = []
    cases = {"directional": {"front-right": (0.5, 0.5, 1.0, 0.0), "left": (-1.0, 0.3, 0.5, 0.0)},
             "positional": {"near": (0.5, 0.5, 1.5, 1.0), "far-left": (-2.0, 1.0, 3.0, 1.0)}}
    for kind, lights in cases.items():
        for name, position in lights.items():
            for surf in ("sphere", "plane"):
                light = _world(Light(index=0, position=position))
                out.append(_scene(f"lighting/{kind}/{surf}/{name}",
                                  f"{kind} light ({name}) fixed in the world, on the {surf}, with specular",
                                  Lighting(lights=(light,), front_material=SHINY),
                                  params(kind=kind, surface=surf, position=vec_text(position)),
                                  draws=surface(surf)))
    return out


ATTENUATION = ((1, 0, 0), (0.5, 0, 0), (2, 0, 0), (0, 1, 0), (0.5, 0.5, 0), (0, 0, 1), (0.25, 0.25, 0.25),
               (1, 0.5, 0.25), (0.2, 0, 0.5))


def attenuation_scenes() -> list[Scene]:
    out = []
    for k0, k1, k2 in ATTENUATION:
        light = _world(Light(index=0, position=(0.3, 0.2, 1.0, 1.0), constant_attenuation=float(k0),
                             linear_attenuation=float(k1), quadratic_attenuation=float(k2)))
        out.append(_scene(f"lighting/attenuation/k0{num(k0)}-k1{num(k1)}-k2{num(k2)}",
                          f"positional light 1 unit above the plane, attenuation 1 / ({k0:g} + {k1:g} d + {k2:g} d^2)",
                          Lighting(lights=(light,)), params(k0=k0, k1=k1, k2=k2), draws=surface("plane")))
    return out


def _spot(cutoff: float, exponent: float, placement: str) -> Light:
    """A spot light over the plane: `inside` covers the whole surface, `at` puts the cone's edge across it,
    `outside` points away from it."""
    if cutoff == 90.0:  # the cone is a half-space: aim along the plane for "at"
        position, direction = (0.0, 0.0, 0.5, 1.0), {"inside": (0.0, 0.0, -1.0), "at": (1.0, 0.0, 0.0),
                                                    "outside": (0.0, 0.0, 1.0)}[placement]
    else:
        t = math.tan(math.radians(cutoff))
        height = {"inside": 1.6 / t, "at": 0.6 / t, "outside": 2.0}[placement]
        position = (0.0, 0.0, quantize(height), 1.0)
        direction = (0.0, 0.0, 1.0) if placement == "outside" else (0.0, 0.0, -1.0)
    return _world(Light(index=0, position=position, spot_direction=direction, spot_cutoff=cutoff,
                        spot_exponent=exponent))


def spot_scenes() -> list[Scene]:
    out = []
    combos = ([(c, e, "at") for c in (15, 30, 45, 60, 90) for e in (0, 10, 128)]
              + [(c, 2, "inside") for c in (15, 30, 45, 60, 90)] + [(45, e, "inside") for e in (0, 1, 20, 128)]
              + [(c, 0, "outside") for c in (15, 45, 90)])
    for cutoff, exponent, placement in combos:
        light = _spot(float(cutoff), float(exponent), placement)
        out.append(_scene(f"lighting/spot/cutoff{cutoff}/exponent{exponent}/{placement}",
                          f"spot light, cutoff {cutoff}, exponent {exponent}, surface {placement} the cone",
                          Lighting(lights=(light,)), params(cutoff=cutoff, exponent=exponent, placement=placement,
                                                            position=vec_text(light.position)),
                          draws=surface("plane")))
    return out


def multi_scenes() -> list[Scene]:
    red, green, blue = (1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0)
    rgb3 = (Light(index=0, diffuse=red, specular=red, position=_direction(-60)),
            Light(index=1, diffuse=green, specular=green, position=_direction(0, 60)),
            Light(index=2, diffuse=blue, specular=blue, position=_direction(60)))
    mixed = rgb3 + (_world(Light(index=3, diffuse=(0.5, 0.5, 0.2, 1.0), position=(0.0, -0.8, 1.2, 1.0),
                                 linear_attenuation=0.5)),)
    eight = tuple(Light(index=k, diffuse=(0.3 + 0.1 * (k % 3), 0.2 + 0.1 * (k % 4), 0.5 - 0.05 * k, 1.0),
                        specular=(0.2, 0.2, 0.2, 1.0),
                        position=_direction(45 * k, 20, 0.0) if k % 2 else
                        qvec((1.5 * math.cos(math.radians(45 * k)), 1.5 * math.sin(math.radians(45 * k)))) + (
                            1.0, 1.0)) for k in range(8))
    eight = tuple(_world(light) if light.position[3] else light for light in eight)
    eight_spots = tuple(_world(Light(index=k, diffuse=(0.6, 0.6, 0.6, 1.0), spot_cutoff=25.0, spot_exponent=2.0,
                                     position=qvec((0.6 * math.cos(math.radians(45 * k)),
                                                    0.6 * math.sin(math.radians(45 * k)), 1.5)) + (1.0,)))
                        for k in range(8))
    cases = {
        "2lights/red-green": (rgb3[0:1] + (Light(index=1, diffuse=green, specular=green, position=_direction(60)),),
                              "sphere", "a red light from the left and a green one from the right"),
        "3lights/rgb": (rgb3, "sphere", "red, green and blue lights from three directions"),
        "4lights/mixed": (mixed, "sphere", "three coloured directional lights and an attenuated positional one"),
        "8lights/mixed": (eight, "sphere", "all eight lights at once, directional and positional, all colours"),
        "8lights/spots": (eight_spots, "plane", "eight spot lights in a ring over the plane"),
        "8lights/saturating": (tuple(Light(index=k, diffuse=(0.3, 0.3, 0.3, 1.0), position=_direction(10 * k - 35))
                                     for k in range(8)), "sphere",
                               "eight dim lights from nearby directions summing past 1 (clamped)"),
    }
    return [_scene(f"lighting/multi/{name}", desc, Lighting(lights=lights, front_material=SHINY),
                   params(case=name, lights=len(lights)), draws=surface(surf))
            for name, (lights, surf, desc) in cases.items()]


def colour_scenes() -> list[Scene]:
    red = (1.0, 0.0, 0.0, 1.0)
    green = Material(ambient=(0.0, 1.0, 0.0, 1.0), diffuse=(0.0, 1.0, 0.0, 1.0))
    cases = {
        "red-on-green/diffuse": (Light(index=0, diffuse=red, specular=red, position=(0.3, 0.4, 1.0, 0.0)), green,
                                 "red light on a green surface: only the ambient term shows"),
        "red-on-green/specular": (Light(index=0, diffuse=red, specular=red, position=(0.3, 0.4, 1.0, 0.0)),
                                  Material(ambient=(0.0, 1.0, 0.0, 1.0), diffuse=(0.0, 1.0, 0.0, 1.0),
                                           specular=(1.0, 1.0, 1.0, 1.0), shininess=15.0),
                                  "red light on a green surface with a white specular material: a red highlight"),
        "red-on-green/ambient": (Light(index=0, ambient=red, diffuse=red, specular=red,
                                       position=(0.3, 0.4, 1.0, 0.0)), green,
                                 "red light with a red ambient term on a green surface"),
        "white-on-green": (Light(index=0, position=(0.3, 0.4, 1.0, 0.0)), green, "white light on a green surface"),
        "yellow-on-cyan": (Light(index=0, diffuse=(1.0, 1.0, 0.0, 1.0), position=(0.3, 0.4, 1.0, 0.0)),
                           Material(diffuse=(0.0, 0.8, 0.8, 1.0)), "yellow light on a cyan surface: green remains"),
    }
    return [_scene(f"lighting/colour/{name}", desc, Lighting(lights=(light,), front_material=material),
                   params(case=name, light=vec_text(light.diffuse), material=vec_text(material.diffuse)))
            for name, (light, material, desc) in cases.items()]


def emission_scenes() -> list[Scene]:
    light = Light(index=0, position=(0.3, 0.4, 1.0, 0.0))
    cases = {
        "only": (Lighting(front_material=Material(emission=(0.3, 0.5, 0.1, 1.0))), False,
                 "emission and ambient, no light"),
        "with-light": (Lighting(lights=(light,), front_material=Material(emission=(0.3, 0.0, 0.2, 1.0))), False,
                       "emission added to a diffuse light"),
        "saturating": (Lighting(lights=(light,), front_material=Material(emission=(1.0, 1.0, 1.0, 1.0))), False,
                       "emission of 1: every pixel saturates to white"),
        "back": (Lighting(lights=(light,), two_side=True, back_material=Material(emission=(0.0, 0.3, 0.6, 1.0))),
                 True, "two-sided, emission on the back material only, seen from behind"),
    }
    return [_scene(f"lighting/emission/{name}", desc, lit, params(case=name), draws=surface(reverse=back))
            for name, (lit, back, desc) in cases.items()]


def local_viewer_scenes() -> list[Scene]:
    out = []
    for s in (5, 30, 100):
        material = Material(diffuse=(0.3, 0.3, 0.3, 1.0), specular=(1.0, 1.0, 1.0, 1.0), shininess=float(s))
        for on in (True, False):
            lights = (_world(Light(index=0, position=(-0.5, 0.8, 1.0, 0.0))),)
            out.append(_scene(f"lighting/local-viewer/shininess{s}/{'on' if on else 'off'}",
                              f"specular with local viewer {'on (eye at the origin)' if on else 'off (0, 0, 1)'}, "
                              f"shininess {s}", Lighting(lights=lights, front_material=material, local_viewer=on),
                              params(shininess=s, local_viewer=on), draws=surface("plane")))
    return out


BACK_VIEW = qmat(multiply(MODELVIEW, rotate(180.0, 0.0, 1.0, 0.0)))


def two_sided_scenes() -> list[Scene]:
    """The sphere patch turned away (rotated 180 degrees about y): its triangles are clockwise in the window,
    so back-facing; with two-sided lighting they take the back material and -n."""
    out = []
    back = Material(diffuse=(0.2, 0.6, 0.9, 1.0), ambient=(0.1, 0.3, 0.45, 1.0))
    for light_name, light in (("headlight", Light(index=0, position=(0.0, 0.0, 1.0, 0.0))),
                              ("positional", _world(Light(index=0, position=(0.6, 0.4, -1.5, 1.0)), BACK_VIEW))):
        for two_side in (True, False):
            for mname, material in (("default", Material()), ("coloured", back)):
                out.append(_scene(f"lighting/two-sided/{light_name}/{'on' if two_side else 'off'}/back-{mname}",
                                  f"sphere patch seen from behind, two-sided lighting {'on' if two_side else 'off'}, "
                                  f"{mname} back material, {light_name} light",
                                  Lighting(lights=(light,), two_side=two_side, back_material=material),
                                  params(light=light_name, two_side=two_side, back_material=mname),
                                  modelview=BACK_VIEW))
    for two_side in (True, False):
        lower = surface("plane", cells=8)[:4]
        # the upper half drawn with reversed winding: clockwise, so back-facing, with the same normals
        upper = surface("plane", cells=8, reverse=True)[4:]
        out.append(_scene(f"lighting/two-sided/mixed/{'on' if two_side else 'off'}",
                          f"plane whose lower half faces the viewer and upper half is wound clockwise, "
                          f"two-sided {'on' if two_side else 'off'}",
                          Lighting(lights=(Light(index=0, position=(0.2, 0.3, 1.0, 0.0)),), two_side=two_side,
                                   back_material=back), params(two_side=two_side), draws=lower + upper))
    return out


def two_sided_material_scenes() -> list[Scene]:
    """Front and back materials that differ in every property: the lower half of the plane faces the viewer, the
    upper half is wound clockwise with normals (0, 0, -1), so with two-sided lighting its back faces are lit through
    -n = (0, 0, 1) with the back material (2.14.1: a back face takes the back material and -n). One-sided, the
    upper half takes the front material and n = (0, 0, -1), which faces away: ambient and emission only."""
    front = Material(emission=(0.05, 0.0, 0.0, 1.0), ambient=(0.3, 0.1, 0.1, 1.0), diffuse=(0.8, 0.3, 0.2, 1.0),
                     specular=(0.9, 0.9, 0.5, 1.0), shininess=30.0)
    back = Material(emission=(0.0, 0.05, 0.1, 1.0), ambient=(0.05, 0.1, 0.3, 1.0), diffuse=(0.2, 0.4, 0.9, 1.0),
                    specular=(0.3, 0.8, 0.3, 1.0), shininess=5.0)
    lower = surface("plane", cells=8)[:4]
    upper = surface("plane", normal=(0.0, 0.0, -1.0), cells=8, reverse=True)[4:]
    out = []
    for light_name, light in (("directional", Light(index=0, position=(0.2, 0.3, 1.0, 0.0))),
                              ("positional", _world(Light(index=0, position=(-0.3, 0.4, 1.2, 1.0))))):
        for two_side in (True, False):
            out.append(_scene(f"lighting/two-sided/distinct-materials/{light_name}/{'on' if two_side else 'off'}",
                              f"front and back materials distinct in every property, lower half front-facing, "
                              f"upper half back-facing, {light_name} light, two-sided {'on' if two_side else 'off'}",
                              Lighting(lights=(light,), two_side=two_side, front_material=front, back_material=back,
                                       local_viewer=light_name == "positional"),
                              params(light=light_name, two_side=two_side), draws=lower + upper))
    return out


def separate_specular_scenes() -> list[Scene]:
    out = []
    for s in (10, 40):
        material = Material(diffuse=(0.9, 0.7, 0.5, 1.0), specular=(0.9, 0.9, 0.9, 1.0), shininess=float(s))
        for control in ("single_color", "separate_specular_color"):
            name = "single" if control == "single_color" else "separate"
            out.append(_scene(f"lighting/separate-specular/{name}/shininess{s}",
                              f"{control}: primary and specular clamped {'together' if name == 'single' else 'apart'} "
                              f"per vertex, bright diffuse and highlight, shininess {s}",
                              Lighting(lights=(Light(index=0, position=(0.4, 0.5, 1.0, 0.0)),),
                                       front_material=material, color_control=control),
                              params(color_control=control, shininess=s)))
    return out


def shade_scenes() -> list[Scene]:
    out = []
    for shade in ("flat", "smooth"):
        for surf in ("sphere", "plane"):
            light = _world(Light(index=0, position=(0.4, 0.6, 1.2, 1.0)))
            out.append(_scene(f"lighting/shade/{shade}/{surf}",
                              f"{shade} shading of per-vertex lighting on the {surf}"
                              + (" (the provoking, last, vertex's colour)" if shade == "flat" else ""),
                              Lighting(lights=(light,), front_material=SHINY), params(shade=shade, surface=surf),
                              draws=surface(surf, cells=8 if shade == "flat" else CELLS), shade_model=shade))
    return out


FRAMES = {"yaw35": qmat(multiply(MODELVIEW, rotate(35.0, 0.0, 1.0, 0.0))),
          "tilted": qmat(multiply(MODELVIEW, rotate(-30.0, 1.0, 0.0, 0.0), rotate(20.0, 0.0, 0.0, 1.0)))}


def frame_scenes() -> list[Scene]:
    """The same light position given under the scene's modelview (fixed in the world) or under the identity
    (attached to the camera): only Light.modelview differs."""
    out = []
    for pose, mv in FRAMES.items():
        for kind, position in (("directional", (0.5, 1.0, 2.0, 0.0)), ("positional", (0.5, 1.0, 1.5, 1.0))):
            for frame in ("world", "camera"):
                light = Light(index=0, position=position, modelview=mv if frame == "world" else IDENTITY)
                out.append(_scene(f"lighting/frame/{pose}/{kind}/{frame}",
                                  f"rotated model ({pose}), {kind} light "
                                  + ("fixed in the world" if frame == "world" else "attached to the camera"),
                                  Lighting(lights=(light,), front_material=SHINY),
                                  params(pose=pose, kind=kind, frame=frame, position=vec_text(position)),
                                  modelview=mv))
    return out


# A light modelview that is not a rotation: its upper-left 3x3 and its inverse transpose differ, so transforming the
# spot direction by the wrong one of them (2.14.2: the direction takes the upper-left 3x3 itself) moves the cone.
SHEARED = qmat(multiply(MODELVIEW, rotate(-25.0, 1.0, 0.0, 0.0),
                        ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.5, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))))


def spot_frame_scenes() -> list[Scene]:
    """Spot lights specified under a rotated (or sheared) modelview: the position takes the whole matrix and the
    spot direction its upper-left 3x3 (GL 2.1 section 2.14.2), so a backend that leaves the direction in object
    space, or transforms it as a normal, puts the cone's edge elsewhere on the plane."""
    out = []
    for pose, mv in {**FRAMES, "sheared": SHEARED}.items():
        for frame in ("world", "camera") if pose != "sheared" else ("world",):
            light = Light(index=0, position=(0.2, 0.1, 1.4, 1.0), spot_direction=(0.3, 0.2, -1.0),
                          spot_cutoff=30.0, spot_exponent=4.0, modelview=mv if frame == "world" else IDENTITY)
            out.append(_scene(f"lighting/spot-frame/{pose}/{frame}",
                              f"spot light (cutoff 30, exponent 4) specified under the {pose} modelview"
                              + (" (fixed in the world)" if frame == "world" else " (identity: attached to the "
                                 "camera)") + f", on the plane drawn under the {pose} modelview",
                              Lighting(lights=(light,), front_material=SHINY),
                              params(pose=pose, frame=frame, position=vec_text(light.position),
                                     spot_direction=vec_text(light.spot_direction)),
                              draws=surface("plane"), modelview=mv if pose != "sheared" else FRAMES["tilted"]))
    return out


def edge_scenes() -> list[Scene]:
    """The edge cases of SPEC-NOTES section 1, with exactly representable geometry."""
    out = []
    spec = Material(specular=(1.0, 1.0, 1.0, 1.0), shininess=0.0)
    up = Light(index=0, position=(0.0, 1.0, 0.0, 0.0))  # VP = (0, 1, 0); h = (0, 1, 1) / sqrt 2
    r = 1 / math.sqrt(2)
    for name, normal, desc in (
            ("shininess0-nh0", (0.0, 1.0, -1.0), "n.VP = 1 > 0 but n.h = 0 exactly: (n.h)^0 = 0^0 = 1, full highlight"),
            ("shininess0-nh0-unit", (0.0, r, -r), "unit normal with n.VP > 0 and n.h = 0 exactly: 0^0 = 1"),
            ("shininess0-nh-positive", (0.0, 1.0, 0.0), "shininess 0 with n.h > 0: (n.h)^0 = 1")):
        out.append(_scene(f"lighting/edge/{name}", desc, Lighting(lights=(up,), front_material=spec),
                          params(case=name, normal=vec_text(normal), shininess=0.0),
                          draws=surface("plane", normal=normal)))
    # spot exactly at its cutoff. cutoff 90: the spot points along +y from y = 0, so the row of vertices at y = 0
    # has -VP . s_dir = 0 exactly, while cos(90 degrees) rounds to 6e-17 in double, -4e-8 in float.
    for exponent in (0, 1):
        light = _world(Light(index=0, position=(0.0, 0.0, 0.5, 1.0), spot_direction=(0.0, 1.0, 0.0),
                             spot_cutoff=90.0, spot_exponent=float(exponent)))
        out.append(_scene(f"lighting/edge/spot-at-cutoff90/exponent{exponent}",
                          "a row of vertices exactly on a 90-degree spot cone (the plane through the light)",
                          Lighting(lights=(light,)), params(case="spot-at-cutoff90", exponent=exponent),
                          draws=surface("plane")))
    # cutoff 45 from height 5/8: the vertices at distance 5/8 from the foot, e.g. (3/8, 4/8), (5/8, 0), lie on the
    # cone in exact arithmetic (a 3-4-5 triangle on the 1/8 grid of the 16-cell plane)
    light = _world(Light(index=0, position=(0.0, 0.0, 0.625, 1.0), spot_cutoff=45.0))
    out.append(_scene("lighting/edge/spot-at-cutoff45", "twelve vertices exactly on a 45-degree spot cone",
                      Lighting(lights=(light,)), params(case="spot-at-cutoff45", height=0.625),
                      draws=surface("plane")))
    # a normal exactly perpendicular to the light: no diffuse, and f = 0 so no specular either
    shiny = Material(specular=(1.0, 1.0, 1.0, 1.0), shininess=10.0)
    for name, light, draws, desc in (
            ("perpendicular-directional", Light(index=0, position=(1.0, 0.0, 0.0, 0.0)), surface("plane"),
             "normals (0, 0, 1), light along +x: n.VP = 0, no highlight (f = 0) although n.h > 0"),
            ("perpendicular-positional", _world(Light(index=0, position=(2.0, 0.0, 0.0, 1.0))), surface("plane"),
             "positional light in the plane of the surface: n.VP = 0 at every vertex"),
            ("perpendicular-terminator", Light(index=0, position=(1.0, 0.0, 0.0, 0.0)), surface("sphere"),
             "sphere lit from +x: the middle column of vertices has n.VP = 0 exactly")):
        out.append(_scene(f"lighting/edge/{name}", desc, Lighting(lights=(light,), front_material=shiny),
                          params(case=name), draws=draws))
    return out


SCALE_HALF = ((0.75, 0.0, 0.0, 0.0), (0.0, 0.75, 0.0, 0.0), (0.0, 0.0, 0.75, 0.0), (0.0, 0.0, 0.0, 1.0))


def normal_scenes() -> list[Scene]:
    """Unnormalized normals (GL does not renormalize unless told): scaled normals, and a scaling modelview whose
    inverse transpose scales them, with GL_NORMALIZE and GL_RESCALE_NORMAL."""
    out = []
    light = Light(index=0, position=(0.4, 0.5, 1.0, 0.0))
    for scale in (0.5, 2.0):
        for normalize in (False, True):
            out.append(_scene(f"lighting/normals/scale{num(scale)}/{'normalize' if normalize else 'raw'}",
                              f"normals of length {scale:g}, GL_NORMALIZE {'on' if normalize else 'off'}",
                              Lighting(lights=(light,), front_material=SHINY, normalize=normalize),
                              params(normal_scale=scale, normalize=normalize),
                              draws=surface(normal_scale=scale)))
    mv = multiply(MODELVIEW, SCALE_HALF)
    for name, normalize, rescale in (("raw", False, False), ("rescale", False, True), ("normalize", True, False)):
        out.append(_scene(f"lighting/normals/modelview-scale0.75/{name}",
                          f"modelview scales by 0.75 (eye normals grow by 4/3), "
                          f"GL_RESCALE_NORMAL {'on' if rescale else 'off'}, "
                          f"GL_NORMALIZE {'on' if normalize else 'off'}",
                          Lighting(lights=(light,), front_material=SHINY, normalize=normalize, rescale_normal=rescale),
                          params(modelview_scale=0.75, normalize=normalize, rescale_normal=rescale), modelview=mv))
    return out


def default_scenes() -> list[Scene]:
    """Table 2.10 defaults: light 0 is white, lights 1-7 are black (they add nothing unless given colours)."""
    out = []
    for k in range(8):
        out.append(_scene(f"lighting/defaults/light{k}", f"only light {k} enabled, all its parameters default",
                          Lighting(lights=(Light(index=k),), front_material=SHINY), params(light=k)))
    for k in (3, 7):
        light = Light(index=k, diffuse=(1.0, 1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0, 1.0))
        out.append(_scene(f"lighting/defaults/light{k}-white", f"light {k} given light 0's white colours",
                          Lighting(lights=(light,), front_material=SHINY), params(light=k)))
    return out


def _uv_colour(u: float, v: float):
    return (0.2 + 0.4 * (u + 1), 0.2 + 0.4 * (v + 1), 0.5, 1.0)


def colour_material_scenes() -> list[Scene]:
    out = []
    light = Light(index=0, position=(0.3, 0.5, 1.0, 0.0))
    for mode in ("emission", "ambient", "diffuse", "specular", "ambient_and_diffuse"):
        out.append(_scene(f"lighting/colour-material/{mode}",
                          f"GL_COLOR_MATERIAL {mode}: the vertex colour (varying over the surface) replaces it",
                          Lighting(lights=(light,), front_material=SHINY,
                                   color_material=ColorMaterial(face="front_and_back", mode=mode)),
                          params(mode=mode, face="front_and_back"), draws=surface(color=_uv_colour)))
    for face in ("front", "back"):
        out.append(_scene(f"lighting/colour-material/ambient_and_diffuse-{face}-seen-from-behind",
                          f"colour material on the {face} face only, two-sided, surface seen from behind",
                          Lighting(lights=(Light(index=0, position=(0.0, 0.0, 1.0, 0.0)),), two_side=True,
                                   color_material=ColorMaterial(face=face, mode="ambient_and_diffuse")),
                          params(mode="ambient_and_diffuse", face=face), draws=surface(color=_uv_colour),
                          modelview=BACK_VIEW))
    return out


def shader_scenes() -> list[Scene]:
    """Per-fragment evaluation and Phong's reflection-vector specular (shader backends only)."""
    out = []
    light = Light(index=0, position=(0.5, 0.6, 1.0, 0.0))
    for stage, model, s in (("fragment", "phong", 5), ("fragment", "phong", 20), ("fragment", "phong", 100),
                            ("fragment", "blinn", 20), ("vertex", "phong", 20)):
        material = Material(diffuse=(0.5, 0.4, 0.3, 1.0), specular=(0.9, 0.9, 0.9, 1.0), shininess=float(s))
        out.append(_scene(f"lighting/shader/{stage}-{model}/shininess{s}",
                          f"lighting evaluated per {stage}, {model} specular, shininess {s}",
                          Lighting(lights=(light,), front_material=material, stage=stage, specular_model=model),
                          params(stage=stage, specular_model=model, shininess=s)))
    spot = _spot(30.0, 5.0, "at")
    out.append(_scene("lighting/shader/fragment-blinn/spot",
                      "spot light edge across the plane, evaluated per fragment",
                      Lighting(lights=(spot,), stage="fragment"), params(stage="fragment", cutoff=30.0),
                      draws=surface("plane")))
    return out


def scenes() -> list[Scene]:
    return (ambient_scenes() + diffuse_scenes() + specular_scenes() + direction_scenes() + attenuation_scenes()
            + spot_scenes() + multi_scenes() + colour_scenes() + emission_scenes() + local_viewer_scenes()
            + two_sided_scenes() + two_sided_material_scenes() + separate_specular_scenes() + shade_scenes() + frame_scenes() + spot_frame_scenes() + edge_scenes()
            + normal_scenes() + default_scenes() + colour_material_scenes() + shader_scenes())
