"""``brdfactor view FILE [FILE ...]``: interactive real-time viewer (wgpu + rendercanvas/glfw).

Controls
--------
left drag            orbit the camera about the object
right drag, shift+drag   move the light (its direction, orbiting the object)
wheel                zoom
1..9, n / p          show material 1..9, the next / previous material
+ / -                exposure up / down (by 2^¼)
e                    next environment of --env (the last step: none, the point lights alone)
m                    next environment method of a factored BRDF: auto, lobe, fis (the title
                     shows the table in use: the lobe table, or FIS with its taps)
[ / ]                turn the environment about the up axis by -15 / +15 degrees
t                    toggle the tone map (Reinhard / clamp)
r                    reset camera, light and exposure
q, Escape            quit

The window title shows the material, the exposure and the frame time (GPU submit
to completion, averaged over the last frames). A factor file is rendered with its
generated shader; any other BRDF source is first tabulated at MERL resolution
(isotropic table, see :mod:`brdfactor.render.materials`). ``--frames N
-o OUT.png`` draws N frames, saves the last one as presented and exits
(for tests and scripted captures).

The view starts framed on the mesh, under a three-point light rig — the draggable
key light, a fill light on the other side of the camera and a rim light behind the
object (both follow the camera as it orbits) — and, with ``--exposure auto`` (the
default), each material exposed from a small offscreen render of its own.

``--env FILE|white|sky|studio`` (repeatable) lights the view by environments instead
(:mod:`brdfactor.render.ibl.realtime`; point lights only with ``--lights N``), ``e``
switching between them; a tabulated source is shown under the point lights alone.
"""
from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from PIL import Image

from .._io import atomic_path
from .._optional import require
from ..errors import BRDFactorError, InputError
from ..factor.model import FactoredBRDF
from ..registry import open_source
from ..render.envmaps import get_envmap
from ..render.gpu import ensure_runtime_dir, get_device
from ..render.ibl.prefilter import DEFAULT_HEIGHT
from ..render.ibl.realtime import check_rows
from ..render.ibl.tables import METHODS as ENV_METHODS
from ..render.materials import TabulatedMaterial
from ..render.materials import tabulate
from ..render.meshes import BUILTIN, get_mesh
from ..render.renderer import Renderer
from ..render.scene import Camera, Light, auto_exposure, fit_camera, orbit_direction
from ..render.shaders import source as shader_source
from ._options import check_output, one_line_errors, parse_exposure, parse_size

EXPOSURE_STEP = 2 ** 0.25
#: the initial orbit (radians): azimuth, elevation; and the field of view (degrees)
VIEW_AZIMUTH, VIEW_ELEVATION, VIEW_FOV = 0.35, 0.25, 40.0
#: the fill and rim lights of the rig: (azimuth relative to the camera's, elevation, both
#: degrees; grey intensity). The key light (intensity 3) is the draggable one.
RIG = ((55.0, 10.0, 0.8), (200.0, 35.0, 1.5))
KEY_INTENSITY = 3.0
#: --frames at most (a scripted capture, not a soak test)
MAX_FRAMES = 100_000
#: degrees per press of [ or ] (turning the environment)
ENV_STEP = 15.0
#: point lights of the rig without and with an environment, unless --lights says
DEFAULT_LIGHTS, DEFAULT_ENV_LIGHTS = 3, 0

EXAMPLES = """\
examples:
  brdfactor view satin.bfac                        # drag to orbit, shift+drag the key light
  brdfactor view satin.bfac ggx:alpha=0.2 --mesh venus --env sky --env studio   # e switches
  brdfactor view satin.bfac --mesh teapot --frames 10 -o shot.png --size 640x480
"""


def register(sub):
    p = sub.add_parser("view", help="interactive real-time viewer of factor files (and other sources)",
                       description=__doc__.split("\n\n", 1)[1], epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    one_line_errors(p)
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="factor files (.bfac) or any BRDF source (tabulated first)")
    p.add_argument("--mesh", default="sphere", help=f"mesh spec: a file, a built-in ({', '.join(BUILTIN.choices)}) "
                                                     "or a shared mesh (venus, ...); default sphere")
    p.add_argument("--size", default="960x720", metavar="WxH", help="window size (default 960x720)")
    p.add_argument("--texture-format", choices=["log8", "unorm8", "float16"], default=None,
                   help="factor texture format (default: each model's own 8-bit storage)")
    p.add_argument("--exposure", default="auto", metavar="auto|X",
                   help="initial exposure: a multiplier, or auto (default: each material exposed from a "
                        "small offscreen render, as brdfactor render --exposure auto)")
    p.add_argument("--tonemap", choices=["reinhard", "clamp"], default="reinhard")
    p.add_argument("--lights", type=int, default=None,
                   help="number of lights: 3 (default without --env) is the key (draggable), fill and rim rig; "
                        "1 the key alone, 2 key and fill; more add dim lights around the object; "
                        "0 (default with --env): the environment alone")
    p.add_argument("--env", action="append", metavar="FILE|white|sky|studio",
                   help="light by an environment map (.hdr/.exr/.pfm) or a built-in; repeatable, 'e' switches")
    p.add_argument("--env-method", default="auto", metavar="|".join(ENV_METHODS),
                   help="a factored BRDF's environment table at start (as brdfactor render; 'm' switches; "
                        "'lobe' is the fastest: FIS reads two textures a tap, up to 256 taps)")
    p.add_argument("--env-rows", type=int, default=DEFAULT_HEIGHT, metavar="N",
                   help=f"rows of the prefiltered environment layers (as brdfactor render; default {DEFAULT_HEIGHT})")
    p.add_argument("--frames", type=int, default=0, metavar="N",
                   help=f"draw N frames, then exit (0: run until closed; at most {MAX_FRAMES:,})")
    p.add_argument("-o", "--out", "--screenshot", dest="screenshot", metavar="OUT.png",
                   help="save the last drawn frame as a PNG (with --frames)")
    p.set_defaults(func=run)


class ViewState:
    """Camera, light, material selection and exposure, driven by input events.

    The window-free half of the viewer (tested without a display): ``handle(event)``
    takes rendercanvas event dicts.
    """

    def __init__(self, n_materials: int, *, exposure: float = 1.0, operator: str = "reinhard",
                 radius: float = 1.0, center=(0.0, 0.0, 0.0), distance: float | None = None, n_envs: int = 0,
                 env_method: str = "auto"):
        self.n_materials = n_materials
        self.n_envs = int(n_envs)
        self.env_index, self.env_rotation = 0, 0.0
        if env_method not in ENV_METHODS:
            raise InputError(f"--env-method {env_method!r}: valid choices: {', '.join(ENV_METHODS)}")
        self.env_method = env_method
        self.radius = float(radius)
        self.center = np.asarray(center, dtype=np.float64)
        self.initial_distance = 3.2 * self.radius if distance is None else float(distance)
        self.initial_exposure = float(exposure)
        self.operator = operator
        self.quit = False
        self.reset()
        self._drag = None

    def reset(self):
        self.azimuth, self.elevation, self.distance = VIEW_AZIMUTH, VIEW_ELEVATION, self.initial_distance
        self.light_azimuth, self.light_elevation = -0.6, 0.7
        self.exposure = self.initial_exposure
        self.index = getattr(self, "index", 0)

    def eye(self) -> np.ndarray:
        ce = math.cos(self.elevation)
        return self.center + self.distance * np.array(
            [ce * math.sin(self.azimuth), math.sin(self.elevation), ce * math.cos(self.azimuth)])

    def light_direction(self) -> np.ndarray:
        ce = math.cos(self.light_elevation)
        return np.array([ce * math.sin(self.light_azimuth), math.sin(self.light_elevation),
                         ce * math.cos(self.light_azimuth)])

    def camera(self, width: int, height: int):
        return Camera(eye=self.eye(), target=self.center.copy(), fov_y=VIEW_FOV, width=width, height=height,
                      near=0.01 * self.radius, far=20.0 * self.radius)

    def lights(self, n: int = 3):
        """The key light (draggable), then the fill and rim of :data:`RIG` (placed
        relative to the camera's azimuth, so they follow the orbit), then dim lights
        around the object for ``n > 3``."""
        out = [Light("directional", self.light_direction(), [KEY_INTENSITY] * 3)]
        for az, el, intensity in RIG[:max(n - 1, 0)]:
            out.append(Light("directional", orbit_direction(math.degrees(self.azimuth) + az, el), [intensity] * 3))
        extra = n - 1 - len(RIG)
        for k in range(max(extra, 0)):
            a = 2 * math.pi * k / extra
            out.append(Light("directional", [math.cos(a), 0.3, math.sin(a)], [0.6 / extra] * 3))
        return out

    def handle(self, ev: dict) -> bool:
        """Apply one event; True when the view changed (a redraw is due)."""
        kind = ev.get("event_type")
        if kind == "pointer_down":
            light = ev.get("button") == 2 or "Shift" in ev.get("modifiers", ())
            self._drag = ("light" if light else "orbit", ev["x"], ev["y"])
            return False
        if kind == "pointer_up":
            self._drag = None
            return False
        if kind == "pointer_move" and self._drag is not None:
            what, x0, y0 = self._drag
            dx, dy = ev["x"] - x0, ev["y"] - y0
            self._drag = (what, ev["x"], ev["y"])
            lim = math.pi / 2 - 1e-3
            if what == "orbit":
                self.azimuth -= 0.01 * dx
                self.elevation = min(max(self.elevation + 0.01 * dy, -lim), lim)
            else:
                self.light_azimuth += 0.01 * dx
                self.light_elevation = min(max(self.light_elevation - 0.01 * dy, -lim), lim)
            return True
        if kind == "wheel":
            self.distance = min(max(self.distance * math.exp(0.001 * ev.get("dy", 0.0)), 1.2 * self.radius),
                                15.0 * self.radius)
            return True
        if kind == "key_down":
            key = ev.get("key", "")
            if key == "e" and self.n_envs:
                self.env_index = (self.env_index + 1) % (self.n_envs + 1)
                return True
            if key == "m" and self.n_envs:
                self.env_method = ENV_METHODS[(ENV_METHODS.index(self.env_method) + 1) % len(ENV_METHODS)]
                return True
            if key in ("[", "]") and self.n_envs:
                self.env_rotation = (self.env_rotation + (ENV_STEP if key == "]" else -ENV_STEP)) % 360.0
                return True
            if key in tuple("123456789"):
                k = int(key) - 1
                if k < self.n_materials:
                    self.index = k
                    return True
                return False
            if key in ("n", "p"):
                self.index = (self.index + (1 if key == "n" else -1)) % self.n_materials
                return True
            if key in ("+", "="):
                self.exposure *= EXPOSURE_STEP
                return True
            if key in ("-", "_"):
                self.exposure /= EXPOSURE_STEP
                return True
            if key == "t":
                self.operator = "clamp" if self.operator == "reinhard" else "reinhard"
                return True
            if key == "r":
                self.reset()
                return True
            if key in ("q", "Escape"):
                self.quit = True
                return True
        return False


def table_label(table, method: str) -> str:
    """How a factored material is lit under the environment, for the window title:
    ``"auto: fis 89 taps (of 128)"``, ``"lobe table"``, ...: *method* asked for, and what it gave
    (FIS: its taps after merging, of the pattern's points)."""
    got = f"fis {table.taps} taps (of {table.pattern})" if table.method == "fis" else "lobe table"
    return got if method == table.method else f"{method}: {got}"


def load_materials(files, *, progress=print):
    """Open each file; factored BRDFs as they are, other sources tabulated."""
    out = []
    for f in files:
        src = open_source(f)
        if isinstance(src, FactoredBRDF):
            out.append((f, src))
        else:
            note = "" if src.isotropic else " (anisotropic: the table keeps only its isotropic part)"
            progress(f"{f}: not a factor file; tabulating {src.name} at MERL resolution{note}")
            out.append((f, tabulate(src)))
    return out


class _Blit:
    """Copies the renderer's display image onto the canvas texture."""

    def __init__(self, device, fmt):
        module = device.create_shader_module(code=shader_source("blit"))
        self.pipeline = device.create_render_pipeline(
            layout="auto", vertex={"module": module, "entry_point": "vs_full"},
            primitive={"topology": "triangle-list"},
            fragment={"module": module, "entry_point": "fs_blit", "targets": [{"format": fmt}]})
        self.device = device
        self._group = None
        self._src = None

    def encode(self, src_texture, dst_view):
        if self._src is not src_texture:
            self._group = self.device.create_bind_group(
                layout=self.pipeline.get_bind_group_layout(0),
                entries=[{"binding": 0, "resource": src_texture.create_view()}])
            self._src = src_texture
        enc = self.device.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=[{"view": dst_view, "load_op": "clear", "store_op": "store",
                                                       "clear_value": (0, 0, 0, 1)}])
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(0, self._group)
        rp.draw(3)
        rp.end()
        return enc.finish()


def _read_rgba8(device, texture, width, height, bgra: bool) -> np.ndarray:
    bpr = (width * 4 + 255) // 256 * 256
    data = device.queue.read_texture({"texture": texture, "origin": (0, 0, 0), "mip_level": 0},
                                     {"offset": 0, "bytes_per_row": bpr, "rows_per_image": height},
                                     (width, height, 1))
    img = np.frombuffer(data, np.uint8).reshape(height, -1)[:, :width * 4].reshape(height, width, 4)
    img = img[:, :, [2, 1, 0]] if bgra else img[:, :, :3]
    return np.ascontiguousarray(img)


def _init_glfw(glfw):
    """Initialise GLFW, or raise a one-line error (no display, no X server...)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()
    if not ok:
        why = "; ".join(str(w.message) for w in caught) or "glfw.init() failed"
        hint = "" if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") else \
            " (no DISPLAY is set: run it on a desktop, or under Xvfb: Xvfb :99 & DISPLAY=:99 brdfactor view ...)"
        raise BRDFactorError(f"cannot open a window: {why}{hint}")


def initial_state(mesh, n_materials: int, width: int, height: int, exposure, operator: str,
                  env_method: str = "auto") -> ViewState:
    """The view at start: framed on *mesh* (:func:`fit_camera` from the initial orbit)."""
    lo, hi = mesh.bounds()
    cam = fit_camera(mesh.positions, width, height, azimuth=math.degrees(VIEW_AZIMUTH),
                     elevation=math.degrees(VIEW_ELEVATION), fov_y=VIEW_FOV)
    return ViewState(n_materials, exposure=1.0 if exposure == "auto" else exposure, operator=operator,
                     radius=float(np.max(hi - lo) / 2), center=cam.target,
                     distance=float(np.linalg.norm(cam.eye - cam.target)), env_method=env_method)


def material_exposures(renderer, mesh, materials, state: ViewState, n_lights: int, size=(160, 120),
                       env=None) -> list:
    """The auto exposure of each material: a small offscreen render of the initial view
    (under *env* too, where the material can be lit by one)."""
    cam = state.camera(*size)
    out = []
    for _, mat in materials:
        e = env if env is not None and not isinstance(mat, TabulatedMaterial) else None
        res = renderer.render(mesh, mat, cam, state.lights(n_lights), exposure=1.0, operator=state.operator, env=e)
        out.append(auto_exposure(res.hdr, res.mask, state.operator))
    return out


def light_counts(args) -> tuple:
    """The point lights of the rig ``(without an environment, with one)``."""
    if args.lights is not None:
        return max(args.lights, 1), args.lights
    return DEFAULT_LIGHTS, DEFAULT_ENV_LIGHTS


def run(args) -> int:
    w, h = _check(args)
    exposure = parse_exposure(args.exposure)
    mesh = get_mesh(args.mesh)
    ensure_runtime_dir()
    _init_glfw(require("glfw", "the interactive viewer"))
    materials = load_materials(args.files)
    envs = [get_envmap(spec) for spec in args.env or ()]
    state = initial_state(mesh, len(materials), w, h, exposure, args.tonemap, args.env_method)
    state.n_envs = len(envs)
    device = get_device()
    renderer = Renderer(texture_format=args.texture_format, device=device, env_method=args.env_method,
                        env_rows=args.env_rows)
    base = {}  # (material, environment) -> auto exposure, measured when first shown
    rc_glfw = require("rendercanvas.glfw", "the interactive viewer")
    canvas, context, fmt, can_read = _open_canvas(rc_glfw, device, w, h)
    view = _Viewer(args, canvas, context, fmt, can_read, device, renderer, _Blit(device, fmt), mesh,
                   materials, state, base, envs=envs, auto=exposure == "auto")
    canvas.add_event_handler(view.on_event, "pointer_down", "pointer_move", "pointer_up", "wheel", "key_down")
    canvas.request_draw(view.draw)
    rc_glfw.loop.run()
    if args.screenshot:
        view.save_screenshot(args.screenshot)
    return 0


def _check(args) -> tuple:
    """Check the options; -> the window size ``(w, h)``."""
    w, h = parse_size(args.size, minimum=16)
    if not 0 <= args.frames <= MAX_FRAMES:
        raise InputError(f"--frames must be within 0..{MAX_FRAMES:,}, got {args.frames}")
    if args.screenshot and not args.frames:
        raise InputError("-o/--screenshot needs --frames N (the frame to save)")
    if args.env_method not in ENV_METHODS:
        raise InputError(f"--env-method {args.env_method!r}: valid choices: {', '.join(ENV_METHODS)}")
    check_rows(args.env_rows, "--env-rows")
    if args.screenshot:
        check_output(args.screenshot, "-o")
    if args.lights is not None and not (0 if args.env else 1) <= args.lights <= 64:
        raise InputError(f"--lights must be within {0 if args.env else 1}..64, got {args.lights}")
    parse_exposure(args.exposure)
    return w, h


def _open_canvas(rc_glfw, device, w: int, h: int) -> tuple:
    """A window with a wgpu context in the preferred (non-sRGB) format, readable back when
    the platform allows. -> ``(canvas, context, format, can_read)``."""
    canvas = rc_glfw.RenderCanvas(size=(w, h), title="brdfactor view", update_mode="continuous",
                                  max_fps=240, vsync=False)
    context = canvas.get_context("wgpu")
    fmt = context.get_preferred_format(device.adapter)
    fmt = fmt.removesuffix("-srgb")  # the shader already sRGB-encodes
    try:
        context.configure(device=device, format=fmt, usage="RENDER_ATTACHMENT|COPY_SRC")
        can_read = True
    except Exception:
        context.configure(device=device, format=fmt)
        can_read = False
    return canvas, context, fmt, can_read


@dataclass
class _Viewer:
    """The running window: draws a frame on request, applies input events, keeps the
    frame times and (with ``--frames``) the last frame."""

    args: object
    canvas: object
    context: object
    fmt: str
    can_read: bool
    device: object
    renderer: Renderer
    blit: _Blit
    mesh: object
    materials: list
    state: ViewState
    base_exposure: dict
    envs: list = field(default_factory=list)
    auto: bool = False
    frames: int = 0
    times: list = field(default_factory=list)
    shot: object = None
    renderers: dict = field(default_factory=dict)
    shown: object = None

    def scene(self, mat) -> tuple:
        """``(point lights, environment or None, its name)`` of the current view for *mat*."""
        st = self.state
        n_plain, n_env = light_counts(self.args)
        k = st.env_index if st.env_index < len(self.envs) else None
        if k is None or isinstance(mat, TabulatedMaterial):
            return st.lights(n_plain), None, "point lights" if k is None else "no env: tabulated"
        env = self.renderer.lighting(self.envs[k]).rotated(st.env_rotation)
        where = f"env {self.envs[k].name} {st.env_rotation:g}°"
        if isinstance(mat, FactoredBRDF):
            where += f" {table_label(self.renderer_for(st.env_method).env_binder().table(mat)[0], st.env_method)}"
        return st.lights(n_env) if n_env else [], env, where

    def renderer_for(self, method: str) -> Renderer:
        """The renderer of environment method *method* (the first one's device and options;
        created when first asked for: each keeps its own tables and pipelines)."""
        if self.renderer.env_method == method:
            return self.renderer
        if method not in self.renderers:
            self.renderers[method] = Renderer(texture_format=self.args.texture_format, device=self.device,
                                              env_method=method, env_rows=self.renderer.env_rows)
        return self.renderers[method]

    def exposure_of(self, index: int, mat, lights, env) -> float:
        """The base exposure of material *index* under the current environment (auto: measured
        the first time, from a small offscreen render)."""
        key = (index, self.state.env_index if env is not None else len(self.envs))
        if key not in self.base_exposure:
            if not self.auto:
                return 1.0
            res = self.renderer.render(self.mesh, mat, self.state.camera(160, 120), lights,
                                       operator=self.state.operator, env=env)  # the targets grow back next frame
            self.base_exposure[key] = auto_exposure(res.hdr, res.mask, self.state.operator)
        return self.base_exposure[key]

    def draw(self):
        pw, ph = self.canvas.get_physical_size()
        if pw < 1 or ph < 1:
            return
        st, dev = self.state, self.device
        name, mat = self.materials[st.index]
        cam = st.camera(pw, ph)
        lights, env, where = self.scene(mat)
        exposure = st.exposure * self.exposure_of(st.index, mat, lights, env)
        t0 = time.perf_counter()
        r = self.renderer_for(st.env_method) if env is not None else self.renderer
        cb = r.encode(self.mesh, mat, cam, lights, exposure=exposure, operator=st.operator, env=env)
        dev.queue.submit([cb])
        tex = self.context.get_current_texture()
        dev.queue.submit([self.blit.encode(r.display_texture, tex.create_view())])
        r.wait()
        self.shown = r
        self.times = (self.times + [time.perf_counter() - t0])[-30:]
        self.frames += 1
        ms = 1e3 * float(np.mean(self.times))
        self.canvas.set_title(f"brdfactor view [{st.index + 1}/{len(self.materials)}] {name} | {where} | "
                              f"{ms:.1f} ms ({1e3 / ms:.0f} fps) | exposure {exposure:.3g} {st.operator}")
        if self.args.frames and self.frames >= self.args.frames:
            if self.args.screenshot:
                self.shot = self._read_back(tex, pw, ph)
            st.quit = True
        if st.quit:
            self.canvas.close()

    def _read_back(self, tex, pw, ph) -> np.ndarray:
        """The frame as presented (the window's texture), else the offscreen image."""
        if self.can_read:
            return _read_rgba8(self.device, tex, pw, ph, self.fmt.startswith("bgra"))
        return _read_rgba8(self.device, (self.shown or self.renderer).display_texture, pw, ph, False)

    def on_event(self, ev):
        self.state.handle(ev)
        if self.state.quit:
            self.canvas.close()

    def save_screenshot(self, path):
        """Write the saved frame as a PNG (atomically) and say so."""
        if self.shot is None:
            raise InputError(f"the window closed before frame {self.args.frames} was drawn; no screenshot")
        with atomic_path(path) as tmp:
            Image.fromarray(self.shot, "RGB").save(tmp, format="PNG")
        ms = 1e3 * float(np.mean(self.times)) if self.times else float("nan")
        where = "read back from the window" if self.can_read else "the offscreen image shown in the window"
        print(f"{path}: frame {self.frames} ({self.shot.shape[1]}x{self.shot.shape[0]}, "
              f"{where}), {ms:.1f} ms per frame")
