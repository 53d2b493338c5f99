// GPU twin of `src/backend/cpu/phase_mm.rs`: per slot, Dinkelbach on the SINR ratio with the
// closed-form MM update and the rank-two λ_max. One workgroup per slot (task); the element
// loop and the inner products are split over the workgroup and reduced in shared memory.
// Host side: `src/backend/gpu/phase_mm.rs`; the structs mirror `src/backend/gpu/layout.rs`.
//
// Frame. The CPU iterates v_i = e^{jθ_i} with cascades x_k[i] = conj(h_kr[i]) h_ru[i] / σ.
// Here every element is rotated by the UAV's steering phase, u_i = a_u[i] v_i, so that
// x_k[i] v_i = alpha_k conj(a_k[i]) u_i with a_k the uploaded (slot-independent) response:
// in this frame x_k[i] = alpha_k conj(a_k[i]) and x_j[i] = alpha_j conj(a_j[i]), and the
// update ω = λ_max u + η x̄_k s_k − x̄_j s_j, u_i = ω_i / |ω_i| is the CPU's, element by element
// (|a_u[i]| = 1 commutes with the normalization). No trigonometry inside the iterations;
// a_u enters only at `start` (given phases) and `finish` (θ_i = arg u_i − arg a_u[i]).
//
// Passes: `start` (u from the start phases, s_k, s_j, ratio), then `iterate` as often as the
// host likes (each runs up to `iterations_per_dispatch` iterations of every unfinished slot,
// keeping its state in `states`), then `finish` (phases in fixed-point turns).

const WORKGROUP_SIZE: u32 = 256u;
const TAU_OVER_2_POW_32: f32 = 1.4629180792671596e-9;
const TURNS_PER_RADIAN_2_POW_32: f32 = 683565275.5764316;

// Twin: layout::PhaseParams.
struct PhaseParams {
    elements: u32,
    elements_z: u32,
    // Tasks in this chunk (all of one device).
    tasks: u32,
    max_iterations: u32,
    iterations_per_dispatch: u32,
    // Stop a slot once an iteration raises its ratio by at most this fraction.
    tolerance: f32,
    // Elements each invocation handles in `finish`.
    elements_per_thread: u32,
    // Where a_j starts in `jammer_irs`.
    jammer_offset: u32,
}

// Twin: layout::Steering (see shaders/channel_gain.wgsl).
struct Steering {
    origin: u32,
    step_x_hi: u32,
    step_x_lo: u32,
    step_z_hi: u32,
    step_z_lo: u32,
}

// Twin: layout::PhaseTask. Everything σ-scaled and with the device at 1 W.
struct PhaseTask {
    steering: Steering,
    // 1: start from `phases`, 0: co-phase with the direct link.
    has_init: u32,
    c_k: vec2<f32>,
    c_j: vec2<f32>,
    alpha_k: f32,
    alpha_j: f32,
    // ‖x_k‖², ‖x_j‖² and the Gram determinant ‖x_j‖²‖x_k‖² − |x_jᵀ x̄_k|², formed on the host
    // in f64 (in f32 the determinant cancels when the jammer and device directions align).
    norm_k: f32,
    norm_j: f32,
    gram_det: f32,
    // Where this task's a_k starts in `device_irs`.
    device_offset: u32,
}

// Twin: layout::SlotState. Carried across `iterate` dispatches.
struct SlotState {
    s_k: vec2<f32>,
    s_j: vec2<f32>,
    ratio: f32,
    iterations: u32,
    done: u32,
    // Which of `u_even`/`u_odd` holds the current iterate.
    current: u32,
}

@group(0) @binding(0) var<uniform> params: PhaseParams;
@group(0) @binding(1) var<storage, read> tasks: array<PhaseTask>;
// a_s of the sources, M entries each from `device_offset` and `jammer_offset` (all sources
// in one buffer when they fit one binding, else one device and the jammer per chunk).
@group(0) @binding(2) var<storage, read> device_irs: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> jammer_irs: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> states: array<SlotState>;
// Ping-pong iterates [task][element]: an iteration that would lower the ratio is not taken.
@group(0) @binding(5) var<storage, read_write> u_even: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> u_odd: array<vec2<f32>>;
// Start phases in, optimized phases out, as fixed-point turns [task][element].
@group(0) @binding(7) var<storage, read_write> phases: array<u32>;

var<workgroup> partial: array<vec4<f32>, WORKGROUP_SIZE>;
var<workgroup> shared_state: SlotState;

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

fn steering_turns(s: Steering, i: u32, elements_z: u32) -> u32 {
    let i_x = i / elements_z;
    let i_z = i - i_x * elements_z;
    return s.origin + i_x * s.step_x_hi + mul_hi(i_x, s.step_x_lo) + i_z * s.step_z_hi
        + mul_hi(i_z, s.step_z_lo);
}

fn unit_from_turns(t: u32) -> vec2<f32> {
    let angle = f32(bitcast<i32>(t)) * TAU_OVER_2_POW_32;
    return vec2<f32>(cos(angle), sin(angle));
}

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

// Largest eigenvalue of x̄_j x_jᵀ − η x̄_k x_kᵀ (CPU: `lambda_max`).
fn lambda_max(norm_j: f32, norm_k: f32, gram_det: f32, eta: f32) -> f32 {
    let trace = norm_j - eta * norm_k;
    let det = -eta * max(gram_det, 0.0);
    return 0.5 * trace + sqrt(max(0.25 * trace * trace - det, 0.0));
}

fn ratio_of(s_k: vec2<f32>, s_j: vec2<f32>) -> f32 {
    return norm_sqr(s_k) / (norm_sqr(s_j) + 1.0);
}

fn load_u(current: u32, index: u32) -> vec2<f32> {
    if current == 0u {
        return u_even[index];
    }
    return u_odd[index];
}

fn store_u(current: u32, index: u32, value: vec2<f32>) {
    if current == 0u {
        u_even[index] = value;
    } else {
        u_odd[index] = value;
    }
}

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
fn start(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let m = params.elements;
    let base = slot * m;
    // Co-phasing every cascade with the direct link: u_i = e^{j arg c_k} a_k[i] / |a_k[i]|.
    let toward_direct = task.c_k / max(length(task.c_k), 1e-30);
    var sums = vec4<f32>(0.0);
    for (var i = lid; i < m; i += WORKGROUP_SIZE) {
        let a_k = device_irs[task.device_offset + i];
        var u: vec2<f32>;
        if task.has_init != 0u {
            u = unit_from_turns(phases[base + i] + steering_turns(task.steering, i, params.elements_z));
        } else {
            let r = length(a_k);
            u = select(toward_direct, mul(toward_direct, a_k / r), r > 0.0);
        }
        u_even[base + i] = u;
        let x_k = task.alpha_k * conj(a_k);
        let x_j = task.alpha_j * conj(jammer_irs[params.jammer_offset + i]);
        sums += vec4<f32>(mul(x_k, u), mul(x_j, u));
    }
    let total = workgroup_sum(lid, sums);
    if lid == 0u {
        var state: SlotState;
        state.s_k = task.c_k + total.xy;
        state.s_j = task.c_j + total.zw;
        state.ratio = ratio_of(state.s_k, state.s_j);
        state.iterations = 0u;
        state.done = select(0u, 1u, !(state.ratio > 0.0) || params.max_iterations == 0u);
        state.current = 0u;
        states[slot] = state;
    }
}

@compute @workgroup_size(256)
fn iterate(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let m = params.elements;
    let base = slot * m;
    if lid == 0u {
        shared_state = states[slot];
    }
    var state = workgroupUniformLoad(&shared_state);
    for (var step = 0u; step < params.iterations_per_dispatch; step++) {
        if state.done != 0u {
            break;
        }
        let eta = 1.0 / state.ratio;
        let lambda = lambda_max(task.norm_j, task.norm_k, task.gram_det, eta);
        let next_buffer = 1u - state.current;
        var sums = vec4<f32>(0.0);
        for (var i = lid; i < m; i += WORKGROUP_SIZE) {
            let v = load_u(state.current, base + i);
            let x_k = task.alpha_k * conj(device_irs[task.device_offset + i]);
            let x_j = task.alpha_j * conj(jammer_irs[params.jammer_offset + i]);
            let omega = lambda * v + eta * mul(conj(x_k), state.s_k) - mul(conj(x_j), state.s_j);
            let r = length(omega);
            let next = select(v, omega / r, r > 0.0);
            store_u(next_buffer, base + i, next);
            sums += vec4<f32>(mul(x_k, next), mul(x_j, next));
        }
        let total = workgroup_sum(lid, sums);
        if lid == 0u {
            var s = state;
            let nk = task.c_k + total.xy;
            let nj = task.c_j + total.zw;
            let new_ratio = ratio_of(nk, nj);
            s.iterations += 1u;
            if new_ratio < state.ratio {
                s.done = 1u; // rounding at a fixed point; keep the better iterate
            } else {
                let gain = new_ratio - state.ratio;
                s.s_k = nk;
                s.s_j = nj;
                s.ratio = new_ratio;
                s.current = next_buffer;
                if gain <= params.tolerance * new_ratio {
                    s.done = 1u;
                }
            }
            if s.iterations >= params.max_iterations {
                s.done = 1u;
            }
            shared_state = s;
        }
        state = workgroupUniformLoad(&shared_state);
    }
    if lid == 0u {
        states[slot] = state;
    }
}

@compute @workgroup_size(256)
fn finish(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.y;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let current = states[slot].current;
    let m = params.elements;
    let first = wg.x * WORKGROUP_SIZE * params.elements_per_thread;
    for (var t = 0u; t < params.elements_per_thread; t++) {
        let i = first + t * WORKGROUP_SIZE + lid;
        if i >= m {
            break;
        }
        // θ_i = arg u_i − arg a_u[i], wrapping modulo one turn.
        phases[slot * m + i] = turns_of(load_u(current, slot * m + i))
            - steering_turns(task.steering, i, params.elements_z);
    }
}
