// GPU twin of `src/backend/cpu/channel_gain.rs`: g_k[n] for every device and g_j[n] for the
// jammer, all slots at once. Host side: `src/backend/gpu/channel_gain.rs`; the structs below
// mirror `src/backend/gpu/layout.rs` field by field (tests/shaders.rs checks sizes and offsets).
//
// Units: per slot and source the host scales the amplitudes so that the largest possible
// channel |h_xu| + alpha·M is 1, so `gains` holds g·scale² ≤ 1 (never overflowing f32). The source–IRS responses are uploaded once per scenario divided by their RMS
// magnitude (`source_irs`, unit-free); `SourceLink.alpha` carries the amplitudes back.
// The IRS–UAV steering vector a(q[n]) is generated here from the geometry, with its phase in
// 32-bit fixed-point turns so that no large argument ever reaches cos/sin (see `Steering`);
// in the near field each element adds its exact-distance correction (see `NearField`).
//
// Two passes: `cascade_sums` (grid: element workgroups × slots × source groups) writes one
// partial sum Σ_i conj(a_s[i]) e^{jθ_i} a_u[i] per workgroup and source; `finish_gains` adds a slot's
// partials and forms g = |h_direct + alpha · cascaded|².

const WORKGROUP_SIZE: u32 = 256u;
// Sources handled per `cascade_sums` workgroup: four vec4 lanes of two complex numbers.
const SOURCES_PER_GROUP: u32 = 8u;
const TAU_OVER_2_POW_32: f32 = 1.4629180792671596e-9;

// Twin: layout::GainParams.
struct GainParams {
    // Slots in this chunk.
    slots: u32,
    // K + 1: the devices, then the jammer.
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
}

// Twin: layout::Steering. The phase of a(q)[i] = exp(−j2π(D + d(i_x φ_x + i_z φ_z))/λ) in
// turns, as 2^-32 fixed point: `origin` = frac(−D/λ), the steps −dφ/λ as 64-bit fractions
// (hi, lo). Integer arithmetic wraps, which is exactly the reduction modulo one turn.
struct Steering {
    origin: u32,
    step_x_hi: u32,
    step_x_lo: u32,
    step_z_hi: u32,
    step_z_lo: u32,
}

// Twin: layout::NearField. For the exact distance d_i = D + ℓ_i + c_i of element i, where
// ℓ_i = u·Δ_i is the plane wave's path difference (in `Steering`) and
// c_i = |Δ_i × u|² / (d_i + D + ℓ_i) ≥ 0 its correction, Δ_i = (i_x d, 0, i_z d): the unit
// vector u from the reference element to the node, and D in wavelengths.
struct NearField {
    u_x: f32,
    u_y: f32,
    u_z: f32,
    dist_wavelengths: f32,
}

// Element i's exact-distance terms: the phase correction −c_i/λ in fixed-point turns and the
// amplitude D / d_i. Only c_i/λ, a small number of wavelengths, is formed in f32, as sums of
// non-negative squares over sums of non-negative lengths (no cancellation); its fractional
// part then joins the fixed-point steering phase (host twin: `NearField::correction`).
struct Exact {
    turns: u32,
    amplitude: f32,
}

fn near_field_terms(nf: NearField, i: u32, elements_z: u32, spacing: f32) -> Exact {
    let i_x = i / elements_z;
    let i_z = i - i_x * elements_z;
    let dx = f32(i_x) * spacing;
    let dz = f32(i_z) * spacing;
    let u = vec3<f32>(nf.u_x, nf.u_y, nf.u_z);
    let dist = nf.dist_wavelengths;
    let along = u.x * dx + u.z * dz;
    let px = dz * u.y;
    let py = dz * u.x - dx * u.z;
    let pz = dx * u.y;
    let perp = px * px + py * py + pz * pz;
    // ‖w + Δ_i‖ by components: an error of 2^-24 (D + ‖Δ_i‖), not (D + ‖Δ_i‖)² / d_i.
    let w = dist * u + vec3<f32>(dx, 0.0, dz);
    let d_i = length(w);
    // Where D + ℓ_i < 0 (the node between the reference and element i along the array's
    // plane) the denominator would cancel, and d_i − (D + ℓ_i) is a sum of positives instead.
    let s = dist + along;
    let c = select(perp / (d_i + s), d_i - s, s < 0.0);
    let frac = c - round(c);
    var out: Exact;
    out.turns = bitcast<u32>(i32(clamp(round(-frac * 4294967296.0), -2147483648.0, 2147483520.0)));
    out.amplitude = dist / d_i;
    return out;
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

@group(0) @binding(0) var<uniform> params: GainParams;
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

var<workgroup> partial: array<vec4<f32>, WORKGROUP_SIZE>;

// floor(a · b / 2^32): the high word of a 32 × 32-bit product.
fn mul_hi(a: u32, b: u32) -> u32 {
    let a_lo = a & 0xffffu;
    let a_hi = a >> 16u;
    let b_lo = b & 0xffffu;
    let b_hi = b >> 16u;
    let lo_lo = a_lo * b_lo;
    let hi_lo = a_hi * b_lo;
    let lo_hi = a_lo * b_hi;
    let cross = (lo_lo >> 16u) + (hi_lo & 0xffffu) + lo_hi;
    return a_hi * b_hi + (hi_lo >> 16u) + (cross >> 16u);
}

// Phase of a(q)[i] in fixed-point turns, i = i_x · M_z + i_z.
fn steering_turns(s: Steering, i: u32, elements_z: u32) -> u32 {
    let i_x = i / elements_z;
    let i_z = i - i_x * elements_z;
    return s.origin + i_x * s.step_x_hi + mul_hi(i_x, s.step_x_lo) + i_z * s.step_z_hi
        + mul_hi(i_z, s.step_z_lo);
}

// e^{j 2π t / 2^32}, the argument taken in [−π, π).
fn unit_from_turns(t: u32) -> vec2<f32> {
    let angle = f32(bitcast<i32>(t)) * TAU_OVER_2_POW_32;
    return vec2<f32>(cos(angle), sin(angle));
}

// conj(a) · z for the two complex numbers packed in `a`.
fn conj_mul2(a: vec4<f32>, z: vec2<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.x * z.x + a.y * z.y,
        a.x * z.y - a.y * z.x,
        a.z * z.x + a.w * z.y,
        a.z * z.y - a.w * z.x,
    );
}

// Sum of `value` over the workgroup, returned to every invocation.
fn workgroup_sum(lid: u32, value: vec4<f32>) -> vec4<f32> {
    partial[lid] = value;
    for (var stride = WORKGROUP_SIZE / 2u; stride > 0u; stride >>= 1u) {
        workgroupBarrier();
        if lid < stride {
            partial[lid] += partial[lid + stride];
        }
    }
    workgroupBarrier();
    let total = partial[0];
    workgroupBarrier();
    return total;
}

@compute @workgroup_size(256)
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
        var turns = theta[slot * params.chunk_elements + local]
            + steering_turns(geometry.steering, i, params.elements_z);
        var amplitude = 1.0;
        if params.near_field != 0u {
            let exact = near_field_terms(geometry.near, i, params.elements_z,
                                         params.spacing_wavelengths);
            turns += exact.turns;
            amplitude = exact.amplitude;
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
        // Uniform: `group` is a workgroup id and `params` a uniform.
        if 2u * p + group * SOURCES_PER_GROUP < params.sources {
            let total = workgroup_sum(lid, cascaded[p]);
            if lid == 0u {
                partials[out + 2u * p] = total.xy;
                partials[out + 2u * p + 1u] = total.zw;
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
    let slot = index / params.sources;
    let source = index - slot * params.sources;
    let stride = params.groups * SOURCES_PER_GROUP;
    var cascaded = vec2<f32>(0.0);
    for (var w = 0u; w < params.total_workgroups; w++) {
        cascaded += partials[(slot * params.total_workgroups + w) * stride + source];
    }
    let link = links[index];
    let total = link.direct + link.alpha * cascaded;
    gains[index] = dot(total, total);
}
