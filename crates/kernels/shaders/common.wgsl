// Shared by every kernel module. The host compiles each module as the prelude of its variant
// (`WORKGROUP_SIZE`, and for the phase kernels `JAMMERS` and `RESIDENT`: `ShaderVariant` in
// `src/backend/gpu/shaders.rs`), then this file, then its family's files. This file holds
// the link model's denominator, the steering phase of the IRS–UAV response in fixed-point
// turns, the near field's per-element corrections, the complex helpers and the workgroup
// reductions; the structs mirror `src/backend/gpu/layout.rs`. Each family declares `SUMS`,
// the complex numbers one reduced value holds.

const TAU_OVER_2_POW_32: f32 = 1.4629180792671596e-9;

// Twin: `Links::interference_w` (the model crate's `model/link.rs`). The SINR's denominator
// in the task's scale: the jamming at the UAV plus the noise floor.
fn interference(jamming: f32, noise: f32) -> f32 {
    return jamming + noise;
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

// Twin: layout::AmplitudeLaw. The elements' reflection law (CPU: `model::amplitude`):
// `practical` 0 is unit amplitude at every phase; 1 is
// β(θ) = (1 − min)((sin(θ − phase) + 1)/2)^steepness + min, with `phase` in rad.
struct AmplitudeLaw {
    practical: u32,
    min: f32,
    phase: f32,
    steepness: f32,
}

// β of the phase shift θ given in fixed-point turns (1 under the ideal law).
fn beta_of_turns(law: AmplitudeLaw, t: u32) -> f32 {
    if law.practical == 0u {
        return 1.0;
    }
    let angle = f32(bitcast<i32>(t)) * TAU_OVER_2_POW_32;
    let x = clamp(0.5 * (sin(angle - law.phase) + 1.0), 0.0, 1.0);
    // pow(0, α) is exp2(α log2 0), which WGSL leaves undefined.
    let dip = select(0.0, pow(x, law.steepness), x > 0.0);
    return (1.0 - law.min) * dip + law.min;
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

// ---------------------------------------------------------------------------------------
// Complex numbers, as vec2<f32> (re, im).

const TURNS_PER_RADIAN_2_POW_32: f32 = 683565275.5764316;

// arg z in fixed-point turns.
fn turns_of(z: vec2<f32>) -> u32 {
    let scaled = round(atan2(z.y, z.x) * TURNS_PER_RADIAN_2_POW_32);
    return bitcast<u32>(i32(clamp(scaled, -2147483648.0, 2147483520.0)));
}

fn mul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

fn conj(a: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x, -a.y);
}

fn norm_sqr(a: vec2<f32>) -> f32 {
    return dot(a, a);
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

// ---------------------------------------------------------------------------------------
// Reductions of `Sums` (SUMS complex numbers) over a workgroup, through the one workgroup
// array `partial`: the tree `workgroup_sum`, whose total every invocation receives, and the
// serial `resident_total`; and the Kahan-compensated sum an invocation keeps of its share.

var<workgroup> partial: array<Sums, WORKGROUP_SIZE>;

alias Sums = array<vec2<f32>, SUMS>;

fn zero_sums() -> Sums {
    var s: Sums;
    for (var i = 0u; i < SUMS; i++) {
        s[i] = vec2<f32>(0.0);
    }
    return s;
}

// sums + x u, entry by entry.
fn add_products(sums: Sums, x: Sums, u: vec2<f32>) -> Sums {
    var out = sums;
    for (var s = 0u; s < SUMS; s++) {
        out[s] += mul(x[s], u);
    }
    return out;
}

// Sum of `value` over the workgroup, returned to every invocation.
fn workgroup_sum(lid: u32, value: Sums) -> Sums {
    partial[lid] = value;
    for (var stride = WORKGROUP_SIZE / 2u; stride > 0u; stride >>= 1u) {
        workgroupBarrier();
        if lid < stride {
            for (var s = 0u; s < SUMS; s++) {
                partial[lid][s] += partial[lid + stride][s];
            }
        }
    }
    workgroupBarrier();
    let total = partial[0];
    workgroupBarrier();
    return total;
}

// An invocation's share of a pass is summed in blocks of BLOCK elements, and the blocks
// into a Kahan-compensated total (`add_compensated`): a plain running f32 sum of the n =
// M / WORKGROUP_SIZE terms loses about sqrt(n) roundings of the running value, and where the
// IRS nulls a jammer that loss is all there is of its amplitude (docs/gpu-bench.md, "Tier
// choice", has the figures).
const BLOCK: u32 = 32u;

// A Kahan-compensated sum: `carry` keeps what the rounding of `sum` lost.
struct Compensated {
    sum: Sums,
    carry: Sums,
}

fn zero_compensated() -> Compensated {
    return Compensated(zero_sums(), zero_sums());
}

// c + x, Kahan's compensated step per component.
fn add_compensated(c: Compensated, x: Sums) -> Compensated {
    var out = c;
    for (var q = 0u; q < SUMS; q++) {
        let y = x[q] - c.carry[q];
        let t = c.sum[q] + y;
        out.carry[q] = (t - c.sum[q]) - y;
        out.sum[q] = t;
    }
    return out;
}

fn compensated_total(c: Compensated) -> Sums {
    var out = c.sum;
    for (var q = 0u; q < SUMS; q++) {
        out[q] -= c.carry[q];
    }
    return out;
}

// The workgroup's total of the invocations' `part`, in invocation 0 (zero in the others):
// invocation 0 adds them in order (compensated) past one barrier. The resident kernels reduce
// this way: a tree of barriers costs lavapipe a coroutine switch per 8 invocations at each of
// its log2(WORKGROUP_SIZE) levels, more than the serial sum. The caller puts a barrier before
// `partial` is written again.
fn resident_total(lid: u32, part: Sums) -> Sums {
    partial[lid] = part;
    workgroupBarrier();
    var total = zero_compensated();
    if lid == 0u {
        for (var i = 0u; i < WORKGROUP_SIZE; i++) {
            total = add_compensated(total, partial[i]);
        }
    }
    return compensated_total(total);
}
