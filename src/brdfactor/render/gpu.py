"""The wgpu (WebGPU) device the renderer and the shader tests use.

One adapter and device are requested lazily and shared by the process. Any
WebGPU implementation works; on a machine without a GPU, Mesa's software Vulkan
driver (lavapipe) serves. When no adapter can be found, :class:`GPUUnavailableError`
says which system packages provide one.
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from .._optional import require
from ..errors import BRDFactorError

#: Debian/Ubuntu packages that give wgpu a software (lavapipe) or hardware adapter
SYSTEM_PACKAGES = ("libegl1", "libgl1", "mesa-vulkan-drivers")

_device = None
_adapter = None


class GPUUnavailableError(BRDFactorError, RuntimeError):
    """No WebGPU adapter could be created."""


def ensure_runtime_dir() -> str:
    """Set ``XDG_RUNTIME_DIR`` to a private (0700) temporary folder if it is unset.

    Mesa's Vulkan loader and the windowing libraries warn or fail without it (e.g.
    in containers and CI). Returns the folder in use.
    """
    cur = os.environ.get("XDG_RUNTIME_DIR")
    if cur and os.path.isdir(cur):
        return cur
    path = os.path.join(tempfile.gettempdir(), f"brdfactor-xdg-{os.getuid()}")
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    st = os.lstat(path)
    if not (os.path.isdir(path) and not os.path.islink(path) and st.st_uid == os.getuid()):
        path = tempfile.mkdtemp(prefix="brdfactor-xdg-")  # someone else's: use a fresh one
    os.chmod(path, 0o700)
    os.environ["XDG_RUNTIME_DIR"] = path
    return path


def get_adapter():
    """The shared :class:`wgpu.GPUAdapter` (high performance preferred)."""
    global _adapter
    if _adapter is None:
        ensure_runtime_dir()
        wgpu = require("wgpu", "GPU rendering")
        try:
            adapter = wgpu.gpu.request_adapter_sync(power_preference="high-performance")
        except Exception as exc:  # wgpu raises RuntimeError flavours
            adapter, err = None, exc
        else:
            err = None
        if adapter is None:
            why = f" ({err})" if err else ""
            raise GPUUnavailableError(
                f"no WebGPU adapter found{why}; install a GPU driver, or Mesa's software "
                f"Vulkan driver with: apt-get install {' '.join(SYSTEM_PACKAGES)}")
        _adapter = adapter
    return _adapter


def get_device():
    """The shared :class:`wgpu.GPUDevice` (created on first use)."""
    global _device
    if _device is None:
        adapter = get_adapter()
        _device = adapter.request_device_sync()
    return _device


def adapter_summary() -> str:
    """One line naming the adapter, e.g. ``"llvmpipe (LLVM 15.0.6) (Vulkan, CPU)"``."""
    info = get_adapter().info
    return f"{info.get('device', '?')} ({info.get('backend_type', '?')}, {info.get('adapter_type', '?')})"


def available() -> bool:
    """True when a device can be created (never raises)."""
    try:
        get_device()
        return True
    except Exception:
        return False


def run_pair_kernel(device, pipeline, wi, wo, *, io_group: int = 0, outputs: int = 1, groups=None,
                    workgroup: int = 64):
    """Run a compute kernel over direction pairs and read its results back.

    The kernel reads the pairs at binding 0 of bind group *io_group* (an array of
    ``vec4``: l, v interleaved, xyz used) and writes *outputs* ``vec4`` per pair to
    binding 1 of that group; *groups* maps other bind-group indices to bind groups
    (textures, samplers). One invocation per pair, *workgroup* per workgroup.

    Returns
    -------
    (N, outputs, 4) float64 array (computed in float32)
    """
    wgpu = require("wgpu", "GPU compute")
    n = wi.shape[0]
    dirs = np.zeros((n, 2, 4), np.float32)
    dirs[:, 0, :3], dirs[:, 1, :3] = wi, wo
    usage = wgpu.BufferUsage
    inp = device.create_buffer_with_data(data=dirs, usage=usage.STORAGE)
    out = device.create_buffer(size=max(n, 1) * outputs * 16, usage=usage.STORAGE | usage.COPY_SRC)
    io = device.create_bind_group(layout=pipeline.get_bind_group_layout(io_group), entries=[
        {"binding": 0, "resource": {"buffer": inp, "offset": 0, "size": inp.size}},
        {"binding": 1, "resource": {"buffer": out, "offset": 0, "size": out.size}}])
    enc = device.create_command_encoder()
    cp = enc.begin_compute_pass()
    cp.set_pipeline(pipeline)
    for index, group in sorted({**(groups or {}), io_group: io}.items()):
        cp.set_bind_group(index, group)
    cp.dispatch_workgroups((n + workgroup - 1) // workgroup)
    cp.end()
    device.queue.submit([enc.finish()])
    res = np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(-1, outputs, 4)[:n]
    return res.astype(np.float64)
