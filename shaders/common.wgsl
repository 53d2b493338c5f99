// Shared by both kernels: the host prepends this file to `channel_gain.wgsl` and to
// `phase_mm.wgsl` (`CHANNEL_GAIN_WGSL`, `PHASE_MM_WGSL` in `src/backend/gpu/mod.rs`). The
// steering phase of the IRS–UAV response in fixed-point turns, and the near field's
// per-element corrections; the structs mirror `src/backend/gpu/layout.rs`.

const TAU_OVER_2_POW_32: f32 = 1.4629180792671596e-9;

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
