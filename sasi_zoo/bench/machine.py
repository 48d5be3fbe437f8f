"""The machine a bench ran on, its reduced-precision support and its matmul rate (the practical limit)."""

from __future__ import annotations

import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import torch

BF16_FLAGS = ("avx512_bf16", "amx_bf16", "amx_tile")


def cpu_info() -> dict[str, Any]:
    """CPU model name and the flags that decide bf16 speed (from ``/proc/cpuinfo`` where it exists)."""
    model, flags = platform.processor() or platform.machine(), set()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                model = value.strip()
            elif key.strip() == "flags":
                flags = set(value.split())
    keep = ("avx2", "avx512f", "avx512_vnni", *BF16_FLAGS)
    return {"model": model, "flags": sorted(f for f in keep if f in flags), "cores": _cores()}


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def bf16_native(device: torch.device) -> tuple[bool, str]:
    """Whether bf16 runs on dedicated hardware here, and why (CPUs need AVX512-BF16 or AMX)."""
    if device.type == "cuda":
        ok = torch.cuda.is_bf16_supported()
        return ok, "CUDA device supports bf16" if ok else "this CUDA device has no bf16"
    found = [f for f in BF16_FLAGS if f in cpu_info()["flags"]]
    if found:
        return True, f"CPU has {', '.join(found)}"
    return False, "CPU has no AVX512-BF16 or AMX: bf16 falls back to fp32"


def machine_record(device: torch.device) -> dict[str, Any]:
    """Everything a bench JSON records about where it ran."""
    import sasi_zoo

    record: dict[str, Any] = {
        "cpu": cpu_info(),
        "threads": torch.get_num_threads(),
        "device": str(device),
        "python": sys.version.split()[0],
        "torch": torch.__version__,
        "sasi_zoo": sasi_zoo.__version__,
        "platform": platform.platform(),
        "load_average": _load_average(),
    }
    if device.type == "cuda":
        record["gpu"] = torch.cuda.get_device_name(device)
    return record


def _load_average() -> list[float] | None:
    import os

    return [round(v, 2) for v in os.getloadavg()] if hasattr(os, "getloadavg") else None


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def matmul_gflops(device: torch.device, dtype: torch.dtype, size: int = 2048, repeats: int = 5) -> float:
    """Median GFLOP/s of a ``size x size`` matmul in ``dtype``, after one warm-up."""
    a = torch.randn(size, size, device=device).to(dtype)
    b = torch.randn(size, size, device=device).to(dtype)
    times = []
    with torch.inference_mode():
        a @ b
        for _ in range(repeats):
            sync(device)
            start = time.perf_counter()
            a @ b
            sync(device)
            times.append(time.perf_counter() - start)
    return 2 * size**3 / statistics.median(times) / 1e9
