// GPU twin of `src/backend/cpu/phase_mm.rs`: per slot, Dinkelbach on the SINR ratio with the
// closed-form MM update and the rank-two λ_max. One workgroup per slot (task); the element
// loop and the inner products are split over the workgroup and reduced in shared memory.
// Host side: `src/backend/gpu/phase_mm.rs`; the structs mirror `src/backend/gpu/layout.rs`.
// The host compiles it after `shaders/common.wgsl` (`Steering`, `NearField` and their functions).
//
// Frame. The CPU iterates v_i = e^{jθ_i} with cascades x_k[i] = conj(h_kr[i]) h_ru[i] / σ (in
// f64). Here the numerator's and the denominator's amplitudes come each scaled so that their
// largest possible value is 1 (host: `task_twin`), with the noise term `task.noise` in place of
// the CPU's 1; the iterates are the same, since the Dinkelbach surrogate only scales.
// Here every element is rotated by the UAV's steering phase, u_i = a_u[i] v_i / |a_u[i]|, so
// that x_k[i] v_i = alpha_k r_i conj(a_k[i]) u_i with a_k the uploaded (slot-independent)
// response and r_i = |a_u[i]| (1 in the far field, D / d_i in the near field, recomputed
// from the geometry wherever it is needed): in this frame x_k[i] = alpha_k r_i conj(a_k[i])
// and x_j[i] = alpha_j r_i conj(a_j[i]), and the
// update ω = λ_max u + η x̄_k s_k − x̄_j s_j, u_i = ω_i / |ω_i| is the CPU's, element by element
// (the positive r_i commutes with the normalization). No trigonometry inside the iterations;
// a_u enters only at `start` (given phases) and `finish` (θ_i = arg u_i − arg a_u[i]).
//
// Two kernels, the same iterations:
// - Streaming (real GPUs): `start` (u from the start phases, s_k, s_j, ratio), then `iterate`
//   as often as the host likes (each runs up to `iterations_per_dispatch` iterations of every
//   unfinished slot, keeping its state in `states` and its iterate in `u_even`/`u_odd`), then
//   `finish` (phases in fixed-point turns). Every iteration streams u, a_k and a_j through
//   storage buffers.
// - Resident (CPU adapters such as lavapipe, where storage-buffer access is a bounds-checked
//   gather or scatter per lane and costs more than the arithmetic): `iterate_resident` alone.
//   Each invocation keeps its ≤ RESIDENT elements of x_k, x_j and of two iterates in private
//   arrays for a whole dispatch; a slot the host marks FRESH is started in the same dispatch,
//   and a slot that stops writes its phases at once, so storage buffers are touched once per
//   dispatch, not once per iteration. A slot still running at the end of a dispatch parks its
//   iterate in `u_even`/`u_odd` for the next one.

// The host compiles the resident kernel with these two lines rewritten to the sizes of one
// tier (`ResidentTier` in `src/backend/gpu/phase_mm.rs`); as written they are the streaming kernel's.
const WORKGROUP_SIZE: u32 = 256u;
const RESIDENT: u32 = 16u;

// SlotState::done.
const RUNNING: u32 = 0u;
const DONE: u32 = 1u;
// Set by the host: `iterate_resident` starts the slot (the streaming `start` ignores it).
const FRESH: u32 = 2u;
// The smallest curvature factor (CPU: `MIN_CURVATURE`).
const MIN_CURVATURE: f32 = 0.015625;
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
    // 1: exact per-element distances (`NearField`); 0: the plane wave alone.
    near_field: u32,
    // Element spacing d / λ.
    spacing_wavelengths: f32,
    // 1: adapt the curvature factor (PhaseMethod::Adaptive); 0: plain MM (factor 1).
    adaptive: u32,
    _pad: u32,
}

// Twin: layout::PhaseTask. The device at 1 W; the numerator's amplitudes scaled so that the
// largest possible is 1, the denominator's so that its largest value (noise included) is 1.
struct PhaseTask {
    steering: Steering,
    near: NearField,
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
    // σ² in the denominator's scale, in (0, 1].
    noise: f32,
    _pad: u32,
}

// Twin: layout::SlotState. Carried across `iterate` dispatches.
struct SlotState {
    s_k: vec2<f32>,
    s_j: vec2<f32>,
    ratio: f32,
    iterations: u32,
    // RUNNING, DONE or FRESH.
    done: u32,
    // Which of `u_even`/`u_odd` holds the current iterate.
    current: u32,
    // The step's curvature is curvature · λ_max: 1 is the MM step (CPU: `Curvature`).
    curvature: f32,
    _pad: u32,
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

fn ratio_of(s_k: vec2<f32>, s_j: vec2<f32>, noise: f32) -> f32 {
    return norm_sqr(s_k) / (norm_sqr(s_j) + noise);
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

// Element i of the UAV's response beyond the plane wave: the exact-distance terms in the
// near field, none (0 turns, amplitude 1) in the far field.
fn element_terms(task: PhaseTask, i: u32) -> Exact {
    if params.near_field != 0u {
        return near_field_terms(task.near, i, params.elements_z, params.spacing_wavelengths);
    }
    return Exact(0u, 1.0);
}

// The phase of a_u[i] in fixed-point turns, given its `element_terms`.
fn uav_turns(task: PhaseTask, i: u32, exact: Exact) -> u32 {
    return steering_turns(task.steering, i, params.elements_z) + exact.turns;
}

// The start iterate of element i (at `index` in `phases`): the given phases, or co-phasing
// every cascade with the direct link, u_i = e^{j arg c_k} a_k[i] / |a_k[i]|.
fn start_iterate(task: PhaseTask, a_k: vec2<f32>, index: u32, i: u32, exact: Exact) -> vec2<f32> {
    if task.has_init != 0u {
        return unit_from_turns(phases[index] + uav_turns(task, i, exact));
    }
    // A direct link too weak for f32 next to the cascade leaves any common phase optimal.
    let c = length(task.c_k);
    let toward_direct = select(vec2<f32>(1.0, 0.0), task.c_k / c, c > 0.0);
    let r = length(a_k);
    return select(toward_direct, mul(toward_direct, a_k / r), r > 0.0);
}

// The state after `start_iterate`, from the workgroup's sums of x_k u and x_j u.
fn started(task: PhaseTask, total: vec4<f32>) -> SlotState {
    var state: SlotState;
    state.s_k = task.c_k + total.xy;
    state.s_j = task.c_j + total.zw;
    state.ratio = ratio_of(state.s_k, state.s_j, task.noise);
    state.iterations = 0u;
    state.done = select(RUNNING, DONE, !(state.ratio > 0.0) || params.max_iterations == 0u);
    state.current = 0u;
    state.curvature = 1.0;
    return state;
}

// One element of the MM update: u_i = ω_i / |ω_i|, ω = λ_max v + η x̄_k s_k − x̄_j s_j, with
// b_k = η s_k and b_j = s_j (a zero ω keeps v).
fn mm_update(v: vec2<f32>, x_k: vec2<f32>, x_j: vec2<f32>, lambda: f32, b_k: vec2<f32>,
             b_j: vec2<f32>) -> vec2<f32> {
    let omega = lambda * v + mul(conj(x_k), b_k) - mul(conj(x_j), b_j);
    let r = length(omega);
    return select(v, omega / r, r > 0.0);
}

// The state after an iteration whose new iterate has the workgroup sums `total`: taken if it
// does not lower the ratio (`current` then names the new iterate), and stopped once the gain
// is within the tolerance or the iterations are used up. Adaptive: a taken step halves the
// curvature factor (down to MIN_CURVATURE), a step not taken quadruples it (up to 1) and the
// slot runs on; at factor 1 (MM's own step) a step not taken ends the slot.
fn judged(state: SlotState, task: PhaseTask, total: vec4<f32>) -> SlotState {
    var s = state;
    let nk = task.c_k + total.xy;
    let nj = task.c_j + total.zw;
    let new_ratio = ratio_of(nk, nj, task.noise);
    s.iterations += 1u;
    if new_ratio < state.ratio {
        if params.adaptive != 0u && state.curvature < 1.0 {
            s.curvature = min(4.0 * state.curvature, 1.0); // a bolder step overshot
        } else {
            s.done = DONE; // rounding at a fixed point; keep the better iterate
        }
    } else {
        if params.adaptive != 0u {
            s.curvature = max(0.5 * state.curvature, MIN_CURVATURE);
        }
        let gain = new_ratio - state.ratio;
        s.s_k = nk;
        s.s_j = nj;
        s.ratio = new_ratio;
        s.current = 1u - state.current;
        if gain <= params.tolerance * new_ratio {
            s.done = DONE;
        }
    }
    if s.iterations >= params.max_iterations {
        s.done = DONE;
    }
    return s;
}

// The slot's state, the same in every invocation of the workgroup.
fn shared_load(lid: u32, slot: u32) -> SlotState {
    if lid == 0u {
        shared_state = states[slot];
    }
    return workgroupUniformLoad(&shared_state);
}

// `next`, formed by invocation 0, handed to every invocation of the workgroup.
fn broadcast(lid: u32, next: SlotState) -> SlotState {
    if lid == 0u {
        shared_state = next;
    }
    return workgroupUniformLoad(&shared_state);
}

// arg u_i − arg a_u[i] in fixed-point turns, wrapping modulo one turn.
fn phase_turns(task: PhaseTask, u: vec2<f32>, i: u32) -> u32 {
    return turns_of(u) - uav_turns(task, i, element_terms(task, i));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn start(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let m = params.elements;
    let base = slot * m;
    var sums = vec4<f32>(0.0);
    for (var i = lid; i < m; i += WORKGROUP_SIZE) {
        let a_k = device_irs[task.device_offset + i];
        let exact = element_terms(task, i);
        let u = start_iterate(task, a_k, base + i, i, exact);
        u_even[base + i] = u;
        let x_k = task.alpha_k * exact.amplitude * conj(a_k);
        let x_j = task.alpha_j * exact.amplitude * conj(jammer_irs[params.jammer_offset + i]);
        sums += vec4<f32>(mul(x_k, u), mul(x_j, u));
    }
    let total = workgroup_sum(lid, sums);
    if lid == 0u {
        states[slot] = started(task, total);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn iterate(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let m = params.elements;
    let base = slot * m;
    var state = shared_load(lid, slot);
    for (var step = 0u; step < params.iterations_per_dispatch; step++) {
        if state.done != RUNNING {
            break;
        }
        let eta = 1.0 / state.ratio;
        let lambda = state.curvature * lambda_max(task.norm_j, task.norm_k, task.gram_det, eta);
        let b_k = eta * state.s_k;
        let next_buffer = 1u - state.current;
        var sums = vec4<f32>(0.0);
        for (var i = lid; i < m; i += WORKGROUP_SIZE) {
            let amplitude = element_terms(task, i).amplitude;
            let x_k = task.alpha_k * amplitude * conj(device_irs[task.device_offset + i]);
            let x_j = task.alpha_j * amplitude * conj(jammer_irs[params.jammer_offset + i]);
            let next = mm_update(load_u(state.current, base + i), x_k, x_j, lambda, b_k,
                                 state.s_j);
            store_u(next_buffer, base + i, next);
            sums += vec4<f32>(mul(x_k, next), mul(x_j, next));
        }
        state = broadcast(lid, judged(state, task, workgroup_sum(lid, sums)));
    }
    if lid == 0u {
        states[slot] = state;
    }
}

// One MM iteration over an invocation's resident elements, from `source` into `dest`; returns
// its share of the sums of x_k u and x_j u.
fn resident_pass(source: ptr<function, array<vec2<f32>, RESIDENT>>,
                 dest: ptr<function, array<vec2<f32>, RESIDENT>>,
                 x_k: ptr<function, array<vec2<f32>, RESIDENT>>,
                 x_j: ptr<function, array<vec2<f32>, RESIDENT>>,
                 count: u32, lambda: f32, b_k: vec2<f32>, b_j: vec2<f32>) -> vec4<f32> {
    var sums = vec4<f32>(0.0);
    for (var t = 0u; t < count; t++) {
        let next = mm_update((*source)[t], (*x_k)[t], (*x_j)[t], lambda, b_k, b_j);
        (*dest)[t] = next;
        sums += vec4<f32>(mul((*x_k)[t], next), mul((*x_j)[t], next));
    }
    return sums;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn iterate_resident(@builtin(workgroup_id) wg: vec3<u32>,
                    @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let m = params.elements;
    let base = slot * m;
    var state = shared_load(lid, slot);
    if state.done == DONE {
        return;
    }
    // Elements lid, lid + WORKGROUP_SIZE, ...; the host keeps m ≤ RESIDENT · WORKGROUP_SIZE.
    let count = min(select(0u, (m - 1u - lid) / WORKGROUP_SIZE + 1u, lid < m), RESIDENT);
    var x_k: array<vec2<f32>, RESIDENT>;
    var x_j: array<vec2<f32>, RESIDENT>;
    // The two iterates; `state.current` names the one the state describes.
    var u_0: array<vec2<f32>, RESIDENT>;
    var u_1: array<vec2<f32>, RESIDENT>;
    let fresh = state.done == FRESH;
    var sums = vec4<f32>(0.0);
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        let a_k = device_irs[task.device_offset + i];
        let exact = element_terms(task, i);
        x_k[t] = task.alpha_k * exact.amplitude * conj(a_k);
        x_j[t] = task.alpha_j * exact.amplitude * conj(jammer_irs[params.jammer_offset + i]);
        if fresh {
            u_0[t] = start_iterate(task, a_k, base + i, i, exact);
            sums += vec4<f32>(mul(x_k[t], u_0[t]), mul(x_j[t], u_0[t]));
        } else if state.current == 0u {
            u_0[t] = u_even[base + i];
        } else {
            u_1[t] = u_odd[base + i];
        }
    }
    if fresh {
        state = broadcast(lid, started(task, workgroup_sum(lid, sums)));
    }
    for (var step = 0u; step < params.iterations_per_dispatch; step++) {
        if state.done != RUNNING {
            break;
        }
        let eta = 1.0 / state.ratio;
        let lambda = state.curvature * lambda_max(task.norm_j, task.norm_k, task.gram_det, eta);
        let b_k = eta * state.s_k;
        var part: vec4<f32>;
        if state.current == 0u {
            part = resident_pass(&u_0, &u_1, &x_k, &x_j, count, lambda, b_k, state.s_j);
        } else {
            part = resident_pass(&u_1, &u_0, &x_k, &x_j, count, lambda, b_k, state.s_j);
        }
        state = broadcast(lid, judged(state, task, workgroup_sum(lid, part)));
    }
    // A stopped slot writes its phases; a running one parks its iterate for the next dispatch.
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        let u = select(u_1[t], u_0[t], state.current == 0u);
        if state.done == DONE {
            phases[base + i] = phase_turns(task, u, i);
        } else {
            store_u(state.current, base + i, u);
        }
    }
    if lid == 0u {
        states[slot] = state;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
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
        phases[slot * m + i] = phase_turns(task, load_u(current, slot * m + i), i);
    }
}
