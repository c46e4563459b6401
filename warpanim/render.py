"""Preview videos with pyrender, offscreen: ``Preview`` renders frames in its own thread while
the simulation produces them (the paper's visualisation thread) and writes an MP4
(imageio-ffmpeg) and optionally PNG frames.

    with Preview("out/demo.mp4", fps=30, characters=[ch], bounds=(lo, hi), boxes=contact.boxes) as video:
        video.feed(group, frame_q, status)      # q [N, nq] of one output frame; returns at once
    # the file appears (atomically) once the last frame is encoded

Each character model's bodies are meshes built from its MJCF geoms; instances are coloured by
status (running grey, done blue, failed red). The camera frames the crowd's region from the
front and above; the ground is a grey plane with a 1 m grid. At most ``max_instances`` per
group are drawn (a preview, not the export). OpenGL through EGL, headless (Mesa's software
rasteriser where there is no GPU; .ci/run installs it), else OSMesa, with a shim for the
PyOpenGL 3.1.0 that pyrender 0.1.45 pins (``_osmesa_shim``). ``PYOPENGL_PLATFORM`` is set
before pyrender is imported; pyrender, trimesh and imageio are imported only here.
"""

from __future__ import annotations

import os
import pathlib
import queue
import threading

import numpy as np

from .atomic import atomic_path
from .dynamics import forward_kinematics
from .rotations import matrix, pose
from .usd import STATUS_COLOR, _geom_mesh

MAX_INSTANCES = 256


def _gl_platform():
    """EGL if libEGL loads, else OSMesa; respects a PYOPENGL_PLATFORM already set."""
    if "PYOPENGL_PLATFORM" not in os.environ:
        import ctypes.util
        os.environ["PYOPENGL_PLATFORM"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"
    if os.environ["PYOPENGL_PLATFORM"] == "osmesa":
        _osmesa_shim()


def _osmesa_shim():
    """pyrender pins PyOpenGL 3.1.0, whose OSMesa support lacks what pyrender's OSMesa platform
    needs (fixed in PyOpenGL 3.1.5): OSMesaCreateContextAttribs and its constants, and a
    hashable current context. Supply them from libOSMesa, so that the fall-back works with
    the versions the package installs."""
    import ctypes

    import OpenGL.osmesa as osm
    from OpenGL import platform as _p
    if hasattr(osm, "OSMesaCreateContextAttribs"):
        return
    lib = _p.PLATFORM.OSMesa
    create = lib.OSMesaCreateContextAttribs
    create.restype, create.argtypes = ctypes.c_void_p, [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
    def ptr(a):  # numpy or ctypes arrays, as PyOpenGL hands them over
        return a.ctypes.data if hasattr(a, "ctypes") else ctypes.cast(a, ctypes.c_void_p).value

    osm.OSMesaCreateContextAttribs = lambda attrs, share: create(
        ctypes.cast(ptr(attrs), ctypes.POINTER(ctypes.c_int)), share)
    current = lib.OSMesaGetCurrentContext
    current.restype = ctypes.c_void_p  # an int: PyOpenGL keys its per-context data by it
    _p.PLATFORM.GetCurrentContext = current
    _p.PLATFORM.CurrentContextIsValid = current
    make = lib.OSMesaMakeCurrent
    make.restype = ctypes.c_int
    make.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int]
    osm.OSMesaMakeCurrent = lambda ctx, buf, typ, w, h: make(ctx, ptr(buf), int(typ), w, h)
    destroy = lib.OSMesaDestroyContext
    destroy.argtypes = [ctypes.c_void_p]
    osm.OSMesaDestroyContext = destroy
    for name, value in (("OSMESA_DEPTH_BITS", 0x30), ("OSMESA_PROFILE", 0x33), ("OSMESA_CORE_PROFILE", 0x34),
                        ("OSMESA_CONTEXT_MAJOR_VERSION", 0x36), ("OSMESA_CONTEXT_MINOR_VERSION", 0x37)):
        setattr(osm, name, value)


def body_meshes(ch) -> list:
    """Per body (world excluded): (points [P, 3], triangles [T, 3]) in the body frame, or None."""
    import mujoco
    m = ch.mj_model
    out = [[] for _ in range(ch.nbody)]
    for g in range(m.ngeom):
        b = m.geom_bodyid[g]
        shape = _geom_mesh(m, g) if b > 0 else None
        if shape is None:
            continue
        pts, faces = shape
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        out[b - 1].append((pts @ R.reshape(3, 3).T + m.geom_pos[g], faces))
    meshes = []
    for parts in out:
        if not parts:
            meshes.append(None)
            continue
        pts, tris, base = [], [], 0
        for p, faces in parts:
            pts.append(p)
            for f in faces:  # fan-triangulate quads and polygons
                tris += [(base + f[0], base + f[k], base + f[k + 1]) for k in range(1, len(f) - 1)]
            base += len(p)
        meshes.append((np.concatenate(pts), np.array(tris)))
    return meshes


class Preview:
    """See the module docstring. characters: one Character per group; bounds: ((xmin, ymin),
    (xmax, ymax)) of the region the camera frames (m)."""

    def __init__(self, path, fps: float, characters: list, bounds, size=(640, 360), frames_dir=None,
                 max_instances: int = MAX_INSTANCES, boxes=()):
        self.path, self.fps, self.characters = pathlib.Path(path), float(fps), list(characters)
        self.boxes = list(boxes)  # (centre, half sizes, quat wxyz or None), as ContactParams.boxes
        self.size, self.frames_dir, self.max_instances = size, frames_dir, int(max_instances)
        self.bounds = np.asarray(bounds, float)
        self.frames = 0
        self._queue: queue.Queue = queue.Queue(maxsize=64)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name="warpanim-preview", daemon=True)
        self._thread.start()

    def feed(self, group: int, q: np.ndarray, status: np.ndarray, last_group: bool = True):
        """One output frame of one group: q [N, nq], status [N]; the frame is drawn once its last
        group has been fed (last_group=True)."""
        if self._error:
            raise RuntimeError("the preview thread failed") from self._error
        self._queue.put((group, np.array(q[:self.max_instances]), np.array(status[:self.max_instances]),
                         last_group))

    def close(self):
        self._queue.put(None)
        self._thread.join()
        if self._error:
            raise RuntimeError(f"writing the preview {self.path} failed: {self._error}") from self._error

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        if kind is None:
            self.close()
        else:  # leave no half-written video behind
            self._abort = True
            self._queue.put(None)
            self._thread.join()

    # ------------------------------------------------------------------------- the thread

    def _work(self):
        try:
            with atomic_path(self.path) as tmp:
                self._render_all(tmp)
                if getattr(self, "_abort", False):
                    raise RuntimeError("aborted")
        except BaseException as e:  # reported by feed() and close()
            if not getattr(self, "_abort", False):
                self._error = e
            while True:  # drain, so that feed() never blocks on a dead thread
                try:
                    if self._queue.get_nowait() is None:
                        break
                except queue.Empty:
                    break

    def _render_all(self, tmp):
        _gl_platform()
        import imageio.v2 as imageio
        import pyrender
        import trimesh

        W, H = self.size
        scene = pyrender.Scene(bg_color=[0.93, 0.94, 0.96, 1.0], ambient_light=[0.35, 0.35, 0.35])
        lo, hi = self.bounds
        centre, extent = (lo + hi) / 2, max(float(np.max(hi - lo)), 2.0)
        ground = trimesh.creation.box((extent + 6, extent + 6, 0.02))
        ground.apply_translation([centre[0], centre[1], -0.011])
        scene.add(pyrender.Mesh.from_trimesh(ground, smooth=False, material=pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[0.62, 0.64, 0.66, 1.0])))
        scene.add(self._grid(pyrender, trimesh, centre, extent + 6))
        for box in self.boxes:
            b = trimesh.creation.box(2 * np.asarray(box[1], float))
            quat = box[2] if len(box) > 2 and box[2] is not None else (1.0, 0.0, 0.0, 0.0)
            scene.add(pyrender.Mesh.from_trimesh(b, smooth=False, material=pyrender.MetallicRoughnessMaterial(
                baseColorFactor=[0.8, 0.7, 0.5, 1.0])), pose=pose(np.r_[box[0], np.asarray(quat, float)]))
        cam_pos = np.array([centre[0] - 0.9 * extent - 3.0, centre[1] - 0.35 * extent - 1.0, 0.55 * extent + 1.8])
        cam_pose = _look_at(cam_pos, np.array([centre[0], centre[1], 0.8]))
        scene.add(pyrender.PerspectiveCamera(yfov=np.radians(45), aspectRatio=W / H), pose=cam_pose)
        scene.add(pyrender.DirectionalLight(intensity=3.5), pose=_look_at(cam_pos + [0, -3, 6], [*centre, 0]))
        # per group and body: flat-shaded vertex arrays, drawn once per status colour with
        # every instance of that status as an instance pose (one draw call each)
        shapes = []
        for ch in self.characters:
            per_body = []
            for shape in body_meshes(ch):
                if shape is None:
                    per_body.append(None)
                    continue
                prim = pyrender.Mesh.from_trimesh(trimesh.Trimesh(*shape, process=False), smooth=False).primitives[0]
                per_body.append((prim.positions, prim.normals, prim.indices))
            shapes.append(per_body)
        materials = {k: pyrender.MetallicRoughnessMaterial(baseColorFactor=[*c, 1.0], roughnessFactor=0.8)
                     for k, c in STATUS_COLOR.items()}
        nodes = {}  # group -> its nodes of the last frame
        renderer = pyrender.OffscreenRenderer(W, H)
        writer = imageio.get_writer(str(tmp), format="FFMPEG", fps=self.fps, codec="libx264", quality=7,
                                    macro_block_size=8, pixelformat="yuv420p")
        try:
            while True:
                item = self._queue.get()
                if item is None or getattr(self, "_abort", False):
                    break
                g, q, status, last = item
                x = forward_kinematics(self.characters[g], q)
                T = np.tile(np.eye(4), x.shape[:2] + (1, 1))  # [N, nbody, 4, 4]
                T[..., :3, :3], T[..., :3, 3] = matrix(x[..., 3:]), x[..., :3]
                for node in nodes.pop(g, []):
                    scene.remove_node(node)
                status = np.where(np.isin(status, list(materials)), status, 0)
                mine = nodes[g] = []
                for b, shape in enumerate(shapes[g]):
                    if shape is None:
                        continue
                    for k in np.unique(status):
                        prim = pyrender.Primitive(positions=shape[0], normals=shape[1], indices=shape[2],
                                                  material=materials[int(k)], poses=T[status == k, b])
                        mine.append(scene.add(pyrender.Mesh([prim])))
                if not last:
                    continue
                color, _ = renderer.render(scene)
                writer.append_data(color)
                if self.frames_dir is not None:
                    pathlib.Path(self.frames_dir).mkdir(parents=True, exist_ok=True)
                    imageio.imwrite(pathlib.Path(self.frames_dir) / f"frame_{self.frames:05d}.png", color)
                self.frames += 1
        finally:
            writer.close()
            renderer.delete()
        if self.frames == 0:
            raise RuntimeError("no frames were fed")

    @staticmethod
    def _grid(pyrender, trimesh, centre, size):
        """Thin dark lines every metre."""
        n = int(size // 2)
        boxes = []
        for k in range(-n, n + 1):
            for axis in (0, 1):
                b = trimesh.creation.box((size, 0.015, 0.002) if axis == 0 else (0.015, size, 0.002))
                b.apply_translation([centre[0] + (k if axis == 1 else 0), centre[1] + (k if axis == 0 else 0), 0.001])
                boxes.append(b)
        return pyrender.Mesh.from_trimesh(trimesh.util.concatenate(boxes), smooth=False,
                                          material=pyrender.MetallicRoughnessMaterial(baseColorFactor=[0.4, 0.42, 0.45, 1]))


def _look_at(eye, target, up=(0.0, 0.0, 1.0)):
    """Camera pose (OpenGL: looking down -z) at eye, looking at target."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = s, u, -f, eye
    return T
