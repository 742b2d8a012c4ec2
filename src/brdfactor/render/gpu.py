"""The wgpu (WebGPU) device the renderer and the shader tests use.

One adapter and device are requested lazily and shared by the process. Any
WebGPU implementation works; on a machine without a GPU, Mesa's software Vulkan
driver (lavapipe) serves. When no adapter can be found, :class:`GPUUnavailableError`
says which system packages provide one.
"""
from __future__ import annotations

import os
import tempfile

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
