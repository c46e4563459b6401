"""Warp, initialised quietly, and the choice of device."""

from __future__ import annotations

import functools

import numpy as np
import warp as wp

# No start-up banner or per-module compile messages; warnings and errors still print.
if hasattr(wp, "LOG_WARNING"):
    wp.config.log_level = wp.LOG_WARNING
else:
    wp.config.quiet = True


def resolve_device(device=None) -> str:
    """A Warp device name: ``device`` as given, or CUDA where Warp finds a GPU, else the CPU."""
    if device is None:
        return "cuda:0" if wp.get_cuda_device_count() > 0 else "cpu"
    try:
        return str(wp.get_device(device))
    except Exception as e:
        names = ", ".join(d.alias for d in wp.get_devices())
        raise ValueError(f"unknown device '{device}' (available: {names})") from e


def device_array(v, device, dtype=float):
    """v as a Warp array on ``device``: float32 elements (wp.float32, or a vector type such as
    wp.quat over v's last axis), or int32 for dtype int."""
    return wp.array(np.ascontiguousarray(v, np.int32 if dtype is int else np.float32), dtype=dtype, device=device)


@functools.lru_cache(maxsize=None)
def constant_array(values: tuple, device, dtype=float):
    """device_array of ``values`` (a tuple of numbers), made once per values, device and dtype:
    a constant for kernels, never to be written."""
    return device_array(values, device, dtype)
