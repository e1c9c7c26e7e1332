"""Executor: records a plan (clears, copies, dispatches) into command buffers against a
BufferPool, submits it, reads buffers back, and times the passes."""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np
import wgpu

from .device import DeviceInfo
from .plan import Clear, Copy, Dispatch, Step
from .resources import BufferPool
from .shaders import PipelineCache, shader_bindings

# Frame.timings entries measured on the host rather than passes: the wait for the GPU and the
# readback (PROFILED_WAIT with profile=True, when every pass was already waited for on its
# own) and the whole render() call.
WAIT = "gpu+readback"
PROFILED_WAIT = "wait+readback"
TOTAL = "total"
HOST_TIMINGS = (WAIT, PROFILED_WAIT, TOTAL)


class Executor:
    """Runs plans on one device. Bind groups are made from each dispatch's named bindings
    (resolved to slots through the pass's declarations) and kept until the pool's buffers
    change. Not thread-safe by itself: the Renderer's lock serialises its calls."""

    def __init__(self, device: wgpu.GPUDevice, info: DeviceInfo, pool: BufferPool, pipelines: PipelineCache):
        self.device = device
        self.info = info
        self.pool = pool
        self.pipelines = pipelines
        self._bind_groups: dict = {}
        self._generation = -1
        self._query_set = None

    def close(self) -> None:
        """Release the timestamp query set and the bind groups."""
        if self._query_set is not None:
            self._query_set.destroy()
            self._query_set = None
        self._bind_groups.clear()

    def _bind_groups_of(self, pipeline: wgpu.GPUComputePipeline, step: Dispatch) -> list[wgpu.GPUBindGroup]:
        if self._generation != self.pool.generation:
            self._bind_groups.clear()
            self._generation = self.pool.generation
        key = (step.name, step.defines, step.binds, step.source, step.modules)
        groups = self._bind_groups.get(key)
        if groups is None:
            decls = shader_bindings(step.name, step.defines, step.source, step.modules, self.pipelines.root)
            entries: dict[int, list[dict]] = {}
            for variable, bind in step.binds:
                decl = decls[variable]
                buf = self.pool[bind.buffer]
                size = buf.size - bind.offset if bind.size is None else bind.size
                entries.setdefault(decl.group, []).append({"binding": decl.binding, "resource": {
                    "buffer": buf, "offset": bind.offset, "size": size}})
            groups = [self.device.create_bind_group(layout=pipeline.get_bind_group_layout(g),
                                                    entries=entries.get(g, []))
                      for g in range(max(entries, default=-1) + 1)]
            self._bind_groups[key] = groups
        return groups

    def record(self, encoder: wgpu.GPUCommandEncoder, step: Step, timestamp: int | None = None) -> None:
        """Record one clear, copy or dispatch (with timestamp queries 2k, 2k + 1 when given)."""
        if isinstance(step, Clear):
            encoder.clear_buffer(self.pool[step.buffer], step.offset, step.size)
            return
        if isinstance(step, Copy):
            encoder.copy_buffer_to_buffer(self.pool[step.src], step.src_offset, self.pool[step.dst],
                                          step.dst_offset, step.size)
            return
        pipeline = self.pipelines.get(step.name, step.defines, step.source, step.modules)
        tw = None
        if timestamp is not None:
            tw = {"query_set": self._query_set, "beginning_of_pass_write_index": 2 * timestamp,
                  "end_of_pass_write_index": 2 * timestamp + 1}
        cp = encoder.begin_compute_pass(timestamp_writes=tw)
        cp.set_pipeline(pipeline)
        for gi, group in enumerate(self._bind_groups_of(pipeline, step)):
            cp.set_bind_group(gi, group)
        if step.indirect is not None:
            cp.dispatch_workgroups_indirect(self.pool[step.indirect[0]], step.indirect[1])
        else:
            cp.dispatch_workgroups(*step.grid)
        cp.end()

    def wait(self) -> None:
        """Block until the device has finished everything submitted (a small read is the
        wait: wgpu-py's on_submitted_work_done is not usable here)."""
        self.device.queue.read_buffer(self.pool.ensure("unused", 16))

    def encode(self, steps: Iterable[Step]) -> wgpu.GPUCommandBuffer:
        """``steps`` recorded into one command buffer (submit it with ``device.queue.submit``)."""
        enc = self.device.create_command_encoder()
        for step in steps:
            self.record(enc, step)
        return enc.finish()

    def read_buffer(self, name: str) -> np.ndarray:
        """The bytes of buffer ``name`` now (after the work submitted so far), as uint8."""
        return np.frombuffer(self.device.queue.read_buffer(self.pool[name]), np.uint8).copy()

    def execute(self, steps: list[Step], reads: Iterable[str] = (),
                profile: bool = False) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        """Record and submit the plan, then copy ``reads`` (buffer names) back to the host
        as uint8 arrays: mapped in place where the pool made them mappable, else through one
        staging buffer. Returns them and the ms per pass (``Dispatch.timing_name``).

        Per-pass times come from timestamp queries on GPUs. On CPU adapters (lavapipe)
        timestamps do not bracket the work, so ``profile=True`` instead submits every pass on
        its own and waits for it (wall clock; slower overall, honest per pass)."""
        dev = self.device
        reads = list(reads)
        timings: dict[str, float] = {}
        dispatches = [s for s in steps if isinstance(s, Dispatch)]
        for step in dispatches:         # compile errors surface before any work is submitted
            self.pipelines.get(step.name, step.defines, step.source, step.modules)
        use_ts = self.info.timestamps and self.info.adapter_type != "CPU" and not profile
        if use_ts:
            count = 2 * len(dispatches)
            if self._query_set is None or self._query_set.count < count:
                if self._query_set is not None:
                    self._query_set.destroy()
                self._query_set = dev.create_query_set(type=wgpu.QueryType.timestamp, count=count)
                self.pool.ensure("timestamps", 8 * count)
        enc = dev.create_command_encoder()
        k = 0
        for step in steps:
            if profile and isinstance(step, Dispatch):
                dev.queue.submit([enc.finish()])
                self.wait()                                  # for what came before
                t0 = time.perf_counter()
                dev.queue.submit([self.encode([step])])
                self.wait()
                name = step.timing_name
                timings[name] = timings.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
                enc = dev.create_command_encoder()
                continue
            self.record(enc, step, k if use_ts and isinstance(step, Dispatch) else None)
            k += isinstance(step, Dispatch)
        if use_ts:
            reads.append("timestamps")
            enc.resolve_query_set(self._query_set, 0, 2 * k, self.pool["timestamps"], 0)
        direct = [n for n in reads if self.pool[n].usage & wgpu.BufferUsage.MAP_READ]
        staged = [n for n in reads if n not in direct]
        offsets, total = [], 0
        for name in staged:
            offsets.append(total)
            total += self.pool[name].size
        if staged:
            staging = self.pool.ensure("staging", total)
            for name, off in zip(staged, offsets, strict=True):
                enc.copy_buffer_to_buffer(self.pool[name], 0, staging, off, self.pool[name].size)
        dev.queue.submit([enc.finish()])
        t0 = time.perf_counter()
        data: dict[str, np.ndarray] = {}
        if staged:
            staging.map_sync(wgpu.MapMode.READ, 0, total)
            try:
                raw = staging.read_mapped(0, total, copy=False)
                data = {name: np.frombuffer(raw, np.uint8, self.pool[name].size, off).copy()
                        for name, off in zip(staged, offsets, strict=True)}
            finally:
                staging.unmap()     # a buffer left mapped would fail every later submit
        for name in direct:
            b = self.pool[name]
            b.map_sync(wgpu.MapMode.READ)
            try:
                data[name] = np.frombuffer(b.read_mapped(copy=False), np.uint8).copy()
            finally:
                b.unmap()
        timings[PROFILED_WAIT if profile else WAIT] = (time.perf_counter() - t0) * 1e3
        if use_ts:
            ts = data.pop("timestamps").view(np.uint64)[: 2 * k].astype(np.int64)
            for step, (a, b) in zip(dispatches, ts.reshape(-1, 2), strict=True):
                timings[step.timing_name] = timings.get(step.timing_name, 0.0) + max(0, b - a) / 1e6
        return data, timings
