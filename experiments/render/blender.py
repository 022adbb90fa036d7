"""Render a stored run with Blender's Cycles on the CPU through the `bpy` module (the `render` extra).

    frames, video = render_with_blender("results/scenes/fountain_3d/run.nc", "results/scenes/fountain_3d")

Each snapshot becomes one PNG under OUT/blender/ and all of them OUT/<name>_blender.mp4. In 3D every object
is drawn as its reconstructed surface (experiments.surface: water as clear, slightly blue glass with the
index of refraction of water, other materials as diffuse surfaces in the object's colour); in 2D the
particles are drawn as small spheres in the z = 0 plane, seen from the front. The camera looks at the
domain from the front and above, a sun and a large soft area light light it, the floor is a grey plane.
Simulation coordinates (y up) become Blender's (z up): (x, y, z) -> (x, -z, y).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..surface import mesh as surface_mesh
from .outputs import VideoWriter
from .source import FrameSource, from_run

INSTALL_HINT = ("`--blender` needs Blender's Python module `bpy` (Python 3.11 only, about 370 MB, pins "
                "numpy < 2): pip install -e '.[render]', best in a venv of its own; PLY/OBJ surfaces "
                "(`--surface`) never need it")


@dataclass
class BlenderOptions:
    samples: int = 16  # Cycles samples per pixel (preview quality), denoised
    width: int = 640
    height: int = 368  # a multiple of 16 for the MP4 encoder
    every: int = 1  # render every N-th snapshot
    threads: int | None = None


@dataclass
class BlenderRendered:
    frames: list[Path] = field(default_factory=list)
    video: Path | None = None


def require_bpy():
    try:
        import bpy
    except ImportError:
        raise ConfigError(INSTALL_HINT, where="--blender") from None
    return bpy


def to_blender(x: np.ndarray) -> np.ndarray:
    """Simulation (x, y, z), y up, to Blender (x, -z, y), z up; 2D points get z = 0."""
    if x.shape[1] == 2:
        x = np.column_stack([x, np.zeros(len(x))])
    return np.column_stack([x[:, 0], -x[:, 2], x[:, 1]])


def linear(color) -> tuple[float, float, float]:
    """An sRGB colour (what the scene files give) as the linear RGB Blender's shader inputs take."""
    c = np.asarray(color, float)[:3]
    return tuple(float(v) for v in np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4))


def _material(bpy, name: str, color, water: bool):
    color = linear(color)
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    if water:
        bsdf.inputs["Base Color"].default_value = (0.75, 0.9, 1.0, 1.0)
        bsdf.inputs["Transmission Weight"].default_value = 1.0
        bsdf.inputs["Roughness"].default_value = 0.02
        bsdf.inputs["IOR"].default_value = 1.33
        # a faint blue absorption so thick water reads blue, thin water clear
        out = mat.node_tree.nodes["Material Output"]
        vol = mat.node_tree.nodes.new("ShaderNodeVolumeAbsorption")
        vol.inputs["Color"].default_value = (*color, 1.0)
        vol.inputs["Density"].default_value = 6.0
        mat.node_tree.links.new(vol.outputs["Volume"], out.inputs["Volume"])
    else:
        bsdf.inputs["Roughness"].default_value = 0.55
    return mat


def _mesh_object(bpy, name: str, verts: np.ndarray, faces: np.ndarray, mat):
    me = bpy.data.meshes.new(name)
    me.from_pydata(to_blender(verts).tolist(), [], np.asarray(faces, int).tolist())
    me.update()
    for poly in me.polygons:
        poly.use_smooth = True
    ob = bpy.data.objects.new(name, me)
    ob.data.materials.append(mat)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def _sphere_cloud(bpy, name: str, x: np.ndarray, radius: float, mat):
    """One small sphere per particle: a vertex cloud instancing an icosphere on its vertices."""
    cloud = _mesh_object(bpy, name, x, np.zeros((0, 3), int), mat)
    sphere = bpy.data.meshes.new(f"{name}_sphere")
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=1, radius=radius)
    bm.to_mesh(sphere)
    bm.free()
    child = bpy.data.objects.new(f"{name}_sphere", sphere)
    child.data.materials.append(mat)
    bpy.context.scene.collection.objects.link(child)
    child.parent = cloud
    cloud.instance_type = "VERTS"
    return [cloud, child]


def _stage(bpy, src: FrameSource, opts: BlenderOptions) -> None:
    """Empty scene, Cycles on the CPU, world, floor, lights and camera for the domain of `src`."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = opts.samples
    scene.cycles.use_denoising = True
    scene.cycles.max_bounces = 8
    scene.cycles.transmission_bounces = 8
    scene.render.resolution_x, scene.render.resolution_y = opts.width, opts.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    if opts.threads:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = opts.threads
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.32, 0.38, 0.48, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world = world
    size = np.asarray(src.size, float)
    if src.dim == 2:
        size = np.array([size[0], size[1], 0.0])
    w, h, d = size[0], size[1], size[2]  # sim extents (x, y up, z)
    floor_mat = bpy.data.materials.new("floor")
    floor_mat.use_nodes = True
    floor_mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.62, 0.6, 0.56, 1.0)
    floor_mat.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.8
    span = 4.0 * max(w, h, d)
    floor = _mesh_object(bpy, "floor", np.array([[-span, 0, -span], [span, 0, -span], [span, 0, span],
                                                 [-span, 0, span]], float) + [0.5 * w, 0.0, 0.5 * d],
                         np.array([[0, 3, 2, 1]]), floor_mat)
    floor.location.z -= 1e-3
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", type="SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(40), math.radians(15), math.radians(30))
    scene.collection.objects.link(sun)
    area = bpy.data.objects.new("fill", bpy.data.lights.new("fill", type="AREA"))
    area.data.energy = 200.0 * max(w, h) ** 2
    area.data.size = 2.0 * max(w, h)
    area.location = (0.5 * w, -2.0 * max(w, h) - d, 1.5 * h)
    area.rotation_euler = (math.radians(60), 0.0, 0.0)
    scene.collection.objects.link(area)
    target = bpy.data.objects.new("target", None)
    target.location = tuple(to_blender(np.array([[0.5 * w, 0.35 * h, 0.5 * d]]))[0])
    scene.collection.objects.link(target)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.data.lens = 35.0
    elevation = math.radians(8.0 if src.dim == 2 else 22.0)
    distance = 1.05 * max(w, h * opts.width / opts.height) / (36.0 / cam.data.lens)
    cam.location = (target.location.x + (0.0 if src.dim == 2 else 0.25 * distance),
                    target.location.y - distance * math.cos(elevation) - 0.5 * d,
                    target.location.z + distance * math.sin(elevation))
    track = cam.constraints.new("TRACK_TO")
    track.target, track.track_axis, track.up_axis = target, "TRACK_NEGATIVE_Z", "UP_Y"
    scene.collection.objects.link(cam)
    scene.camera = cam


def _draw_snapshot(bpy, src: FrameSource, i: int, materials: list) -> list:
    """The objects of snapshot i (surfaces in 3D, spheres in 2D); returns what to remove afterwards."""
    x_all = src.position(i)
    made = []
    for k, name in enumerate(src.names):
        sel = (src.object == k) & np.isfinite(x_all).all(axis=1)
        x = x_all[sel]
        if len(x) < 8:
            continue
        if src.dim == 2:
            made += _sphere_cloud(bpy, name, x, 0.6 * src.spacing, materials[k])
            continue
        verts, faces, _ = surface_mesh(x, src.spacing)
        if len(faces):
            made.append(_mesh_object(bpy, name, verts, faces, materials[k]))
    return made


def render_with_blender(run_path: str | os.PathLike, out_dir: str | os.PathLike,
                        options: BlenderOptions | None = None, name: str = "",
                        progress=None) -> BlenderRendered:
    """Render every `options.every`-th snapshot of a run with Cycles into OUT/blender/ and an MP4."""
    bpy = require_bpy()
    opts = options or BlenderOptions()
    out = Path(out_dir)
    frames_dir = out / "blender"
    frames_dir.mkdir(parents=True, exist_ok=True)
    src = from_run(run_path)
    result = BlenderRendered()
    try:
        from engine import Kind  # run.nc's `material` codes are the engine's kinds

        _stage(bpy, src, opts)
        water = int(Kind.WATER)
        kinds = [int(np.bincount(src.material[src.object == k], minlength=5).argmax()) if (src.object == k).any()
                 else water for k in range(len(src.names))]
        materials = [_material(bpy, n, src.colors[k], kinds[k] == water) for k, n in enumerate(src.names)]
        picks = list(range(0, src.n_frames, max(1, opts.every)))
        for j, i in enumerate(picks):
            made = _draw_snapshot(bpy, src, i, materials)
            path = frames_dir / f"frame_{i:05d}.png"
            bpy.context.scene.render.filepath = str(path)
            bpy.ops.render.render(write_still=True)
            result.frames.append(path)
            for ob in made:
                data = ob.data
                bpy.data.objects.remove(ob, do_unlink=True)
                if data is not None and data.users == 0:
                    bpy.data.meshes.remove(data)
            if progress is not None:
                progress(j + 1, len(picks))
        if len(result.frames) > 1:
            result.video = _video(result.frames, out / f"{name or src.title or 'render'}_blender.mp4", src, picks)
        return result
    finally:
        src.close()


def _video(frames: list[Path], path: Path, src: FrameSource, picks: list[int]) -> Path:
    from PIL import Image

    span = float(src.times[picks[-1]] - src.times[picks[0]])
    fps = (len(picks) - 1) / span if span > 0 else 10.0
    writer = VideoWriter(path, min(fps, 50.0))
    for f in frames:
        writer.append(np.asarray(Image.open(f).convert("RGB")))
    return writer.close()


__all__ = ["INSTALL_HINT", "BlenderOptions", "BlenderRendered", "render_with_blender", "require_bpy", "to_blender"]
