"""The frame plan binds buffers by the WGSL variable names each pass declares, and every buffer
it names is declared in the pool's table (no GPU needed)."""

from __future__ import annotations

import itertools

import pytest

from wgraster.config import FrameConfig, ShadowMap
from wgraster.plan import Bind, Clear, Copy, Dispatch, PlanError, build_plan, dispatch, same
from wgraster.resources import BUFFERS
from wgraster.shaders import ShaderError, bindings, pass_bindings

OUTPUT_SETS = (frozenset({"out_color"}), frozenset({"out_color", "out_linear", "out_depth", "out_normal", "out_ids"}))


def configs():
    """Frames that between them use every pass and variant the plan builds."""
    for vis64, gouraud, shadows, generated, outputs, single, culling in itertools.product(
            (True, False), (False, True), ((), (ShadowMap(64, 0), ShadowMap(32, 64 * 64))), (0, 90),
            OUTPUT_SETS, (False, True), (False, True)):
        yield FrameConfig(width=37, height=20, vis64=vis64, num_vertices=120, num_triangles=300,
                          outputs=outputs, gouraud=gouraud, shadows=shadows, generated=generated,
                          features=frozenset({"LOCAL_LIGHTS", "DETAIL", "LIGHT_COUNT=2"}),
                          single_instance=single, occlusion_culling=culling, cluster_culling=culling,
                          chunk_triangles=128)


def test_every_dispatch_binds_exactly_what_its_pass_declares():
    seen = set()
    for config in configs():
        for step in build_plan(config):
            if isinstance(step, Dispatch):
                declared = pass_bindings(step.name, step.defines)
                assert {name for name, _ in step.binds} == set(declared), step.name
                seen.add(step.name)
    assert seen == {"tessellate", "transform", "cull_clusters", "setup", "clip", "bin_count", "bin_scan",
                    "bin_scatter", "raster_tile", "light_vertices", "background", "shade"}


def test_every_buffer_the_plan_names_is_declared_in_the_pool_table():
    for config in configs():
        for step in build_plan(config):
            if isinstance(step, Clear):
                names = [step.buffer]
            elif isinstance(step, Copy):
                names = [step.src, step.dst]
            else:
                names = [b.buffer for _, b in step.binds] + ([step.indirect[0]] if step.indirect else [])
            for name in names:
                assert name in BUFFERS, (step, name)
                assert BUFFERS[name].when is None or BUFFERS[name].when(config), (step, name)


def test_a_plan_follows_its_config():
    config = next(c for c in configs() if c.shadows and c.vis64)
    plan = build_plan(config)
    setups = [s for s in plan if isinstance(s, Dispatch) and s.name == "setup"]
    # three chunks of 128 triangles, for the main view and each of the two shadow maps
    assert len(setups) == 3 * (1 + len(config.shadows)) and len(config.chunks) == 3
    assert [s.bound("chunk").offset for s in setups[-3:]] == [0, 256, 512]
    shadow_targets = [s.bound("vis") for s in setups[:6:3]]
    assert shadow_targets == [Bind("shadow_maps", 0, 4 * 64 * 64), Bind("shadow_maps", 4 * 64 * 64, 4 * 32 * 32)]
    shade = [s for s in plan if isinstance(s, Dispatch) and s.name == "shade"]
    assert len(shade) == 4 and all(s.bound("out_depth") == Bind("unused") for s in shade)


def test_a_missing_or_misspelt_binding_fails_when_the_plan_is_built():
    binds = same("records", "tile_count", "tile_occluder", "status")
    ok = dispatch("bin_count", frozenset(), {"frame": "frame", **binds}, grid=(1, 1, 1))
    assert ok.bound("frame") == Bind("frame")
    with pytest.raises(PlanError, match=r"unbound \['frame'\]"):
        dispatch("bin_count", frozenset(), binds, grid=(1, 1, 1))
    with pytest.raises(PlanError, match=r"not declared \['frames'\]"):
        dispatch("bin_count", frozenset(), {"frames": "frame", **binds}, grid=(1, 1, 1))
    # a variable that only one variant declares
    with pytest.raises(PlanError, match="out_linear"):
        dispatch("shade", frozenset({"COHERENT"}), {})


def test_binding_declarations_are_parsed_by_name():
    code = """
    @group(0) @binding(0) var<uniform> frame: Frame;
    @group(0) @binding(3) var<storage, read> faces: array<u32>;
    @group(1) @binding(0) var<storage, read_write> vis: array<atomic<u64>>;
    @group(0) @binding(1) var<storage> plain: array<u32>;
    """
    decls = bindings(code)
    assert {n: (d.group, d.binding, d.kind) for n, d in decls.items()} == {
        "frame": (0, 0, "uniform"), "faces": (0, 3, "read-only-storage"), "vis": (1, 0, "storage"),
        "plain": (0, 1, "read-only-storage")}
    with pytest.raises(ShaderError, match="declared twice"):
        bindings(code + "@group(0) @binding(3) var<storage, read> other: array<u32>;")
