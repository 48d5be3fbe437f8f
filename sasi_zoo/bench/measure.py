"""Timing (round-robin, median after warm-up), FLOPs (``torch.utils.flop_counter``) and peak memory.

All subjects of one bench are timed interleaved, so that load on a shared machine hits them alike.
FLOPs are counted with ``FlopCounterMode`` under ``no_grad`` (it does not see ops run under
``inference_mode``), in the precision the bench runs. Peak memory on CUDA is the allocator's peak; on CPU,
the largest total size of the storages the forward's ops allocated and still held (activations and
temporaries), tracked at the dispatcher, plus parameters, buffers and inputs.
"""

from __future__ import annotations

import contextlib
import statistics
import time
import weakref
from collections.abc import Callable, Iterator
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_leaves
from torch.utils.flop_counter import FlopCounterMode

from sasi_zoo.bench.machine import sync
from sasi_zoo.bench.subjects import Subject


@contextlib.contextmanager
def precision(device: torch.device, bf16: bool) -> Iterator[None]:
    """bf16 autocast when ``bf16``, else nothing."""
    if bf16:
        with torch.autocast(device.type, dtype=torch.bfloat16):
            yield
    else:
        yield


class PeakStorage(TorchDispatchMode):
    """Peak bytes of live storages created by ops under this mode (``external`` storages not counted)."""

    def __init__(self, external: list[torch.Tensor]) -> None:
        super().__init__()
        self.external = {t.untyped_storage().data_ptr() for t in external}
        self.live: dict[int, list[int]] = {}
        self.current = self.peak = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        out = func(*args, **(kwargs or {}))
        for t in tree_leaves(out):
            if isinstance(t, torch.Tensor):
                self._track(t)
        return out

    def _track(self, t: torch.Tensor) -> None:
        storage = t.untyped_storage()
        ptr = storage.data_ptr()
        if not ptr or ptr in self.external:
            return
        entry = self.live.get(ptr)
        if entry is None:
            entry = self.live[ptr] = [storage.nbytes(), 0]
            self.current += entry[0]
            self.peak = max(self.peak, self.current)
        entry[1] += 1
        weakref.finalize(t, self._release, ptr)

    def _release(self, ptr: int) -> None:
        entry = self.live.get(ptr)
        if entry is not None:
            entry[1] -= 1
            if entry[1] <= 0:
                self.current -= entry[0]
                del self.live[ptr]


def static_bytes(subject: Subject) -> int:
    tensors = [*subject.module.parameters(), *subject.module.buffers(), *subject.inputs]
    return sum(t.numel() * t.element_size() for t in tensors)


def count(subject: Subject, device: torch.device, bf16: bool) -> dict[str, float]:
    """``{"gflops", "peak_memory_mb"}`` of one forward (one extra, untimed call)."""
    module, inputs = subject.module, subject.inputs
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    external = [*module.parameters(), *module.buffers(), *inputs]
    with torch.no_grad(), precision(device, bf16), FlopCounterMode(display=False) as flops:
        with PeakStorage(external) if device.type != "cuda" else contextlib.nullcontext() as peak:
            module(*inputs)
    if device.type == "cuda":
        peak_bytes = torch.cuda.max_memory_allocated(device)
    else:
        peak_bytes = static_bytes(subject) + peak.peak
    return {"gflops": flops.get_total_flops() / 1e9, "peak_memory_mb": peak_bytes / 2**20}


def time_round_robin(
    jobs: dict[str, Callable[[], Any]], device: torch.device, bf16: bool, warmup: int, repeats: int
) -> dict[str, list[float]]:
    """Milliseconds of each job over ``repeats`` rounds, every round running all jobs in turn."""
    times: dict[str, list[float]] = {name: [] for name in jobs}
    with torch.inference_mode(), precision(device, bf16):
        for _ in range(warmup):
            for job in jobs.values():
                job()
        for _ in range(repeats):
            for name, job in jobs.items():
                sync(device)
                start = time.perf_counter()
                job()
                sync(device)
                times[name].append((time.perf_counter() - start) * 1e3)
    return times


def median(values: list[float]) -> float:
    return statistics.median(values)
