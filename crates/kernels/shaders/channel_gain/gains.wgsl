// GPU twin of `src/backend/cpu/channel_gain.rs`: g_k[n] for every device and g_j[n] for each
// jammer, all slots at once. Host side: `src/backend/gpu/channel_gain.rs`; the structs below
// mirror `src/backend/gpu/layout.rs` field by field (tests/shaders.rs checks sizes and offsets).
// The host compiles it after the prelude and `shaders/common.wgsl` (`Steering`, `NearField`,
// the complex helpers and `workgroup_sum`).
//
// Units: per slot and source the host scales the amplitudes so that the largest possible
// channel |h_xu| + alpha·M is 1, so `gains` holds g·scale² ≤ 1 (never overflowing f32). The
// source–IRS responses are uploaded once per scenario divided by their RMS magnitude
// (`source_irs`, unit-free); `SourceLink.alpha` carries the amplitudes back.
// The IRS–UAV steering vector a(q[n]) is generated here from the geometry, with its phase in
// 32-bit fixed-point turns so that no large argument ever reaches cos/sin (see `Steering`,
// common.wgsl); in the near field each element adds its exact-distance correction (`NearField`).
//
// Two passes: `cascade_sums` (grid: element workgroups × slots × source groups) writes one
// partial sum Σ_i conj(a_s[i]) β(θ_i) e^{jθ_i} a_u[i] per workgroup and source; `finish_gains` adds a
// slot's partials and forms g = |h_direct + alpha · cascaded|².

// A reduced value: one vec4 lane of `cascade_sums`, two complex numbers.
const SUMS: u32 = 2u;

// Sources handled per `cascade_sums` workgroup: four vec4 lanes of two complex numbers.
const SOURCES_PER_GROUP: u32 = 8u;

// Twin: layout::GainParams.
struct GainParams {
    // Slots in this chunk.
    slots: u32,
    // K + J: the devices, then the jammers.
    sources: u32,
    // Source groups of SOURCES_PER_GROUP (the z extent of the `cascade_sums` grid).
    groups: u32,
    elements_z: u32,
    // First IRS element of this element chunk, and the chunk's length.
    element_offset: u32,
    chunk_elements: u32,
    // Elements each invocation adds up in `cascade_sums`.
    elements_per_thread: u32,
    // Element workgroups of the whole array (partials per slot and source), and the first of
    // this chunk.
    total_workgroups: u32,
    workgroup_offset: u32,
    // 1: exact per-element distances (`NearField`); 0: the plane wave alone.
    near_field: u32,
    // Element spacing d / λ.
    spacing_wavelengths: f32,
    _pad: u32,
    // The elements' reflection law: element i reflects β(θ_i) e^{jθ_i}.
    law: AmplitudeLaw,
}

// Twin: layout::GainSlot.
struct GainSlot {
    steering: Steering,
    near: NearField,
    // Elements with a phase in this slot; the others reflect nothing (as the CPU's zip).
    phased_elements: u32,
}

// Twin: layout::SourceLink. Per slot and source, both times the host's scale: the direct
// link h_xu and the cascade amplitude alpha = rms|h_xr| · (√ρ/D_ru), so that
// conj(h_xr[i]) h_ru[i] · scale = alpha · conj(a_s[i]) a_u[i] with the uploaded
// a_s = h_xr / rms|h_xr|.
struct SourceLink {
    direct: vec2<f32>,
    alpha: f32,
    _pad: u32,
}

// Read-only storage, not a uniform buffer: see `params` in shaders/phase_mm/slot.wgsl.
@group(0) @binding(0) var<storage, read> params: GainParams;

@group(0) @binding(1) var<storage, read> slots: array<GainSlot>;

// Phases θ_i[n] of this chunk in fixed-point turns, slot-major: [slot][element of chunk].
@group(0) @binding(2) var<storage, read> theta: array<u32>;

// a_s[i] of this element chunk: [group][element][4], each vec4 two complex numbers
// (sources 2p and 2p + 1 of the group); zero beyond the last source.
@group(0) @binding(3) var<storage, read> source_irs: array<vec4<f32>>;

// [slot][workgroup][source slot of all groups]: complex partial sums.
@group(0) @binding(4) var<storage, read_write> partials: array<vec2<f32>>;

@group(0) @binding(5) var<storage, read> links: array<SourceLink>;

// g·scale² per [slot][source].
@group(0) @binding(6) var<storage, read_write> gains: array<f32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn cascade_sums(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let w = wg.x;
    let slot = wg.y;
    let group = wg.z;
    let geometry = slots[slot];
    var cascaded = array<vec4<f32>, 4>();
    let first = w * WORKGROUP_SIZE * params.elements_per_thread;
    for (var t = 0u; t < params.elements_per_thread; t++) {
        let local = first + t * WORKGROUP_SIZE + lid;
        let i = params.element_offset + local;
        if local >= params.chunk_elements || i >= geometry.phased_elements {
            break;
        }
        // e^{jθ_i} a_u[i] as one rotation: both phases are turns, their sum wraps exactly.
        let phase = theta[slot * params.chunk_elements + local];
        var turns = phase + steering_turns(geometry.steering, i, params.elements_z);
        var amplitude = beta_of_turns(params.law, phase);
        if params.near_field != 0u {
            let exact = near_field_terms(geometry.near, i, params.elements_z,
                                         params.spacing_wavelengths);
            turns += exact.turns;
            amplitude *= exact.amplitude;
        }
        let rotated = amplitude * unit_from_turns(turns);
        let base = (group * params.chunk_elements + local) * 4u;
        for (var p = 0u; p < 4u; p++) {
            cascaded[p] += conj_mul2(source_irs[base + p], rotated);
        }
    }
    let out = ((slot * params.total_workgroups + params.workgroup_offset + w) * params.groups
        + group) * SOURCES_PER_GROUP;
    for (var p = 0u; p < 4u; p++) {
        // Uniform: `group` is a workgroup id and `params` read-only storage.
        if 2u * p + group * SOURCES_PER_GROUP < params.sources {
            let total = workgroup_sum(lid, Sums(cascaded[p].xy, cascaded[p].zw));
            if lid == 0u {
                partials[out + 2u * p] = total[0];
                partials[out + 2u * p + 1u] = total[1];
            }
        }
    }
}

@compute @workgroup_size(64)
fn finish_gains(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) grid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let index = (wg.y * grid.x + wg.x) * 64u + lid;
    if index >= params.slots * params.sources {
        return;
    }
    let total = channel(index);
    gains[index] = dot(total, total);
}

// h·scale of [slot][source] `index`: the direct link plus the cascade amplitude times the sum
// of the slot's partials for the source.
fn channel(index: u32) -> vec2<f32> {
    let slot = index / params.sources;
    let source = index - slot * params.sources;
    let stride = params.groups * SOURCES_PER_GROUP;
    var cascaded = vec2<f32>(0.0);
    for (var w = 0u; w < params.total_workgroups; w++) {
        cascaded += partials[(slot * params.total_workgroups + w) * stride + source];
    }
    let link = links[index];
    return link.direct + link.alpha * cascaded;
}

// `finish_gains` with the channel kept complex: h·scale per [slot][source], as two f32 in
// `gains` (re, im). The robust phase step's channels (host: `channel_gain::channels`).
@compute @workgroup_size(64)
fn finish_channels(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) grid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let index = (wg.y * grid.x + wg.x) * 64u + lid;
    if index >= params.slots * params.sources {
        return;
    }
    let total = channel(index);
    gains[2u * index] = total.x;
    gains[2u * index + 1u] = total.y;
}

// The robust phase step's weighted cascades (host: `channel_gain::weighted_cascades`):
// ω[slot][i] = Σ_x w_x conj(a_x[i]) a_u[i] for each element i of this chunk, a_x the uploaded
// source–IRS responses and a_u[i] the IRS–UAV steering (with the near field's exact terms);
// the phases play no part. Here `links[slot][x].direct` holds the weight w_x (the host's
// weight times the cascade amplitude, scaled by the slot's largest), `alpha` is unused, and
// ω goes to `gains` as two f32 (re, im), [slot][element of chunk]. Grid: element workgroups ×
// slots.
@compute @workgroup_size(WORKGROUP_SIZE)
fn weighted_cascades(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let local = wg.x * WORKGROUP_SIZE + lid;
    let slot = wg.y;
    if local >= params.chunk_elements {
        return;
    }
    let i = params.element_offset + local;
    let geometry = slots[slot];
    var turns = steering_turns(geometry.steering, i, params.elements_z);
    var amplitude = 1.0;
    if params.near_field != 0u {
        let exact = near_field_terms(geometry.near, i, params.elements_z,
                                     params.spacing_wavelengths);
        turns += exact.turns;
        amplitude *= exact.amplitude;
    }
    let a_u = amplitude * unit_from_turns(turns);
    var omega = vec2<f32>(0.0);
    for (var x = 0u; x < params.sources; x++) {
        let within = x % SOURCES_PER_GROUP;
        let lane = source_irs[((x / SOURCES_PER_GROUP) * params.chunk_elements + local) * 4u
            + within / 2u];
        let a_x = select(lane.zw, lane.xy, within % 2u == 0u);
        omega += mul(links[slot * params.sources + x].direct, mul(conj(a_x), a_u));
    }
    let out = 2u * (slot * params.chunk_elements + local);
    gains[out] = omega.x;
    gains[out + 1u] = omega.y;
}
