// GPU twin of `src/backend/cpu/phase_mm.rs`: per slot, Dinkelbach on the SINR ratio with the
// closed-form MM update and the λ_max of the rank-(1 + J) matrix, for J jammers. One workgroup per slot (task); the element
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
// and x_j[i] = alpha_j r_i conj(a_j[i]) for each jammer j, and the
// update ω = λ_max u + η x̄_k s_k − Σ_j x̄_j s_j, u_i = ω_i / |ω_i| is the CPU's, element by element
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
// The family search (PhaseMethod::Family) has a streaming kernel only: `start`, then
// `iterate_family` in place of `iterate`, then `finish` (its section at the end of the file).
// On CPU adapters the host compiles `iterate_family` with a workgroup of 8 invocations.

// The host compiles the resident kernel with these two lines rewritten to the sizes of one
// tier (`ResidentTier` in `src/backend/gpu/phase_mm.rs`); as written they are the streaming kernel's.
const WORKGROUP_SIZE: u32 = 256u;
const RESIDENT: u32 = 16u;
// The host compiles every kernel with this line rewritten to the scenario's jammers J.
const JAMMERS: u32 = 1u;
// The jammer entries of the structs shared with the host (`layout::MAX_JAMMERS`).
const MAX_JAMMERS: u32 = 4u;
// The amplitudes a slot tracks: [0] the device's s_k (or x_k), then each jammer's s_j (x_j).
const SUMS: u32 = JAMMERS + 1u;
alias Sums = array<vec2<f32>, SUMS>;
// λ_max's bisection (several jammers) returns this much above the bracket's upper end, so
// that f32 rounding of the secular equation cannot leave it below the true λ_max.
const LAMBDA_MARGIN: f32 = 1e-5;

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
    // Where a_j of jammer 0 starts in `jammer_irs`; jammer j's starts `jammer_stride` later.
    jammer_offset: u32,
    // 1: exact per-element distances (`NearField`); 0: the plane wave alone.
    near_field: u32,
    // Element spacing d / λ.
    spacing_wavelengths: f32,
    // 1: adapt the curvature factor (PhaseMethod::Adaptive); 0: plain MM (factor 1).
    adaptive: u32,
    jammer_stride: u32,
}

// Twin: layout::PhaseTask. The device at 1 W; the numerator's amplitudes scaled so that the
// largest possible is 1, the denominator's so that its largest value (noise included) is 1.
struct PhaseTask {
    steering: Steering,
    near: NearField,
    // 1: start from `phases`, 0: co-phase with the direct link.
    has_init: u32,
    c_k: vec2<f32>,
    // Each jammer's direct link (entries past J unused).
    c_j: array<vec2<f32>, MAX_JAMMERS>,
    alpha_k: f32,
    // Where this task's a_k starts in `device_irs`.
    device_offset: u32,
    // σ² in the denominator's scale, in (0, 1].
    noise: f32,
    // λ_max's data, formed on the host in f64 (CPU: `Spectrum`): ‖x_k‖² outside the jammers'
    // span, the eigenvalues of Σ_j x̄_j x_jᵀ (largest first) and the device's weight on each
    // eigenvector (in f32 these cancel when the jammer and device directions align).
    rest: f32,
    alpha_j: vec4<f32>,
    eigenvalues: vec4<f32>,
    weights: vec4<f32>,
}

// Twin: layout::SlotState. Carried across `iterate` dispatches.
struct SlotState {
    s_k: vec2<f32>,
    s_j: array<vec2<f32>, MAX_JAMMERS>,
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

// Read-only storage, not a uniform buffer: lavapipe inlines the values of a uniform buffer
// that loop bounds and branches read, and compiles the kernel again for each new set of
// values (measured: the 64 × 64 resident tier's first dispatch took 0.4 s with zero params and
// 7.5 s with a solve's), so every new M, chunk or iteration count paid a compile.
@group(0) @binding(0) var<storage, read> params: PhaseParams;
@group(0) @binding(1) var<storage, read> tasks: array<PhaseTask>;
// a_s of the sources, M entries each from `device_offset` and `jammer_offset` (all sources
// in one buffer when they fit one binding, else one device and the jammers per chunk).
@group(0) @binding(2) var<storage, read> device_irs: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> jammer_irs: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> states: array<SlotState>;
// Ping-pong iterates [task][element]: an iteration that would lower the ratio is not taken.
@group(0) @binding(5) var<storage, read_write> u_even: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> u_odd: array<vec2<f32>>;
// Start phases in, optimized phases out, as fixed-point turns [task][element].
@group(0) @binding(7) var<storage, read_write> phases: array<u32>;

var<workgroup> partial: array<Sums, WORKGROUP_SIZE>;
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

// Largest eigenvalue of Σ_j x̄_j x_jᵀ − η x̄_k x_kᵀ (CPU: `Spectrum::lambda_max`): the
// closed form for one jammer, else the largest root of the secular equation
// 1 + η (Σ_j w_j / (λ − α_j) + rest / λ) = 0 by bisection on [max(α_2, 0), α_1].
fn lambda_max(task: PhaseTask, eta: f32) -> f32 {
    let top = task.eigenvalues[0];
    if !(top > 0.0) {
        return 0.0;
    }
    if JAMMERS == 1u {
        let trace = top - eta * (task.weights[0] + task.rest);
        return 0.5 * trace + sqrt(max(0.25 * trace * trace + eta * top * task.rest, 0.0));
    }
    if !(task.weights[0] > 0.0) {
        return top;
    }
    var lo = max(task.eigenvalues[1], 0.0);
    var hi = top;
    for (var step = 0u; step < 48u; step++) {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        var poles = task.rest / mid;
        for (var j = 0u; j < JAMMERS; j++) {
            poles += task.weights[j] / (mid - task.eigenvalues[j]);
        }
        if 1.0 + eta * poles > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return hi * (1.0 + LAMBDA_MARGIN);
}

// |s_k|² / (Σ_j |s_j|² + noise).
fn ratio_of(s: Sums, noise: f32) -> f32 {
    var jamming = noise;
    for (var j = 1u; j < SUMS; j++) {
        jamming += norm_sqr(s[j]);
    }
    return norm_sqr(s[0]) / jamming;
}

// The amplitudes: the direct links plus the workgroup's cascaded sums.
fn with_direct(task: PhaseTask, total: Sums) -> Sums {
    var s = total;
    s[0] += task.c_k;
    for (var j = 0u; j < JAMMERS; j++) {
        s[j + 1u] += task.c_j[j];
    }
    return s;
}

fn state_sums(state: SlotState) -> Sums {
    var s: Sums;
    s[0] = state.s_k;
    for (var j = 0u; j < JAMMERS; j++) {
        s[j + 1u] = state.s_j[j];
    }
    return s;
}

fn set_sums(state: ptr<function, SlotState>, s: Sums) {
    (*state).s_k = s[0];
    for (var j = 0u; j < JAMMERS; j++) {
        (*state).s_j[j] = s[j + 1u];
    }
}

// What the element helpers read of `params`, read once per kernel or pass: a read of the
// storage buffer inside an element loop is a load per element (measured on lavapipe, the
// family search's full solve at M = 38 400: 13.4-15.5 s so, 10.0 s with this frame, and
// 10.7-11.3 s with the params a uniform buffer).
struct ElementFrame {
    elements: u32,
    elements_z: u32,
    near_field: u32,
    spacing_wavelengths: f32,
    jammer_offset: u32,
    jammer_stride: u32,
}

fn element_frame() -> ElementFrame {
    return ElementFrame(params.elements, params.elements_z, params.near_field,
                        params.spacing_wavelengths, params.jammer_offset, params.jammer_stride);
}

// Element i's cascades in the slot's frame: [0] the device's, then each jammer's.
fn cascades(task: PhaseTask, f: ElementFrame, a_k: vec2<f32>, i: u32, amplitude: f32) -> Sums {
    var x: Sums;
    x[0] = task.alpha_k * amplitude * conj(a_k);
    for (var j = 0u; j < JAMMERS; j++) {
        let a_j = jammer_irs[f.jammer_offset + j * f.jammer_stride + i];
        x[j + 1u] = task.alpha_j[j] * amplitude * conj(a_j);
    }
    return x;
}

// sums + x u, entry by entry.
fn add_products(sums: Sums, x: Sums, u: vec2<f32>) -> Sums {
    var out = sums;
    for (var s = 0u; s < SUMS; s++) {
        out[s] += mul(x[s], u);
    }
    return out;
}

fn zero_sums() -> Sums {
    var s: Sums;
    for (var i = 0u; i < SUMS; i++) {
        s[i] = vec2<f32>(0.0);
    }
    return s;
}

// An invocation's share of a pass is summed in blocks of BLOCK elements, and the blocks
// into a Kahan-compensated total (`add_compensated`): a plain running f32 sum of the n =
// M / WORKGROUP_SIZE terms loses about sqrt(n) roundings of the running value, and where the
// IRS nulls a jammer that loss is all there is of its amplitude (measured: the family search
// in workgroups of 8 at M = 2^16 ended 0.003 dB below the CPU's SINR with a plain sum, and
// agrees with this one).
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

// Element i of the UAV's response beyond the plane wave: the exact-distance terms in the
// near field, none (0 turns, amplitude 1) in the far field.
fn element_terms(task: PhaseTask, f: ElementFrame, i: u32) -> Exact {
    if f.near_field != 0u {
        return near_field_terms(task.near, i, f.elements_z, f.spacing_wavelengths);
    }
    return Exact(0u, 1.0);
}

// The phase of a_u[i] in fixed-point turns, given its `element_terms`.
fn uav_turns(task: PhaseTask, f: ElementFrame, i: u32, exact: Exact) -> u32 {
    return steering_turns(task.steering, i, f.elements_z) + exact.turns;
}

// The start iterate of element i (at `index` in `phases`): the given phases, or co-phasing
// every cascade with the direct link, u_i = e^{j arg c_k} a_k[i] / |a_k[i]|.
fn start_iterate(task: PhaseTask, f: ElementFrame, a_k: vec2<f32>, index: u32, i: u32,
                 exact: Exact) -> vec2<f32> {
    if task.has_init != 0u {
        return unit_from_turns(phases[index] + uav_turns(task, f, i, exact));
    }
    // A direct link too weak for f32 next to the cascade leaves any common phase optimal.
    let c = length(task.c_k);
    let toward_direct = select(vec2<f32>(1.0, 0.0), task.c_k / c, c > 0.0);
    let r = length(a_k);
    return select(toward_direct, mul(toward_direct, a_k / r), r > 0.0);
}

// The state after `start_iterate`, from the workgroup's sums of x_k u and each x_j u.
fn started(task: PhaseTask, total: Sums) -> SlotState {
    var state: SlotState;
    let s = with_direct(task, total);
    set_sums(&state, s);
    state.ratio = ratio_of(s, task.noise);
    state.iterations = 0u;
    state.done = select(RUNNING, DONE, !(state.ratio > 0.0) || params.max_iterations == 0u);
    state.current = 0u;
    state.curvature = 1.0;
    return state;
}

// One element of the MM update: u_i = ω_i / |ω_i|, ω = λ_max v + η x̄_k s_k − Σ_j x̄_j s_j,
// with b[0] = η s_k and b[j] = s_j (a zero ω keeps v).
fn mm_update(v: vec2<f32>, x: Sums, lambda: f32, b: Sums) -> vec2<f32> {
    var omega = lambda * v + mul(conj(x[0]), b[0]);
    for (var j = 1u; j < SUMS; j++) {
        omega -= mul(conj(x[j]), b[j]);
    }
    let r = length(omega);
    return select(v, omega / r, r > 0.0);
}

// The update's coefficients b of a state: η s_k, then each s_j.
fn coefficients(state: SlotState, eta: f32) -> Sums {
    var b = state_sums(state);
    b[0] = eta * b[0];
    return b;
}

// The state after an iteration whose new iterate has the workgroup sums `total`: taken if it
// does not lower the ratio (`current` then names the new iterate), and stopped once the gain
// is within the tolerance or the iterations are used up. Adaptive: a taken step halves the
// curvature factor (down to MIN_CURVATURE), a step not taken quadruples it (up to 1) and the
// slot runs on; at factor 1 (MM's own step) a step not taken ends the slot.
fn judged(state: SlotState, task: PhaseTask, total: Sums) -> SlotState {
    var s = state;
    let next = with_direct(task, total);
    let new_ratio = ratio_of(next, task.noise);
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
        set_sums(&s, next);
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
fn phase_turns(task: PhaseTask, f: ElementFrame, u: vec2<f32>, i: u32) -> u32 {
    return turns_of(u) - uav_turns(task, f, i, element_terms(task, f, i));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn start(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let f = element_frame();
    let m = f.elements;
    let base = slot * m;
    var sums = zero_sums();
    for (var i = lid; i < m; i += WORKGROUP_SIZE) {
        let a_k = device_irs[task.device_offset + i];
        let exact = element_terms(task, f, i);
        let u = start_iterate(task, f, a_k, base + i, i, exact);
        u_even[base + i] = u;
        sums = add_products(sums, cascades(task, f, a_k, i, exact.amplitude), u);
    }
    let total = workgroup_sum(lid, sums);
    if lid == 0u {
        states[slot] = started(task, total);
    }
}

// One MM iteration of the streaming kernels, from the iterate in buffer `current` into the
// other one; returns the workgroup's sums of x_k u and each x_j u at the new iterate.
fn streaming_pass(task: PhaseTask, base: u32, lid: u32, current: u32, lambda: f32,
                  b: Sums) -> Sums {
    let f = element_frame();
    var sums = zero_compensated();
    var i = lid;
    while i < f.elements {
        var block = zero_sums();
        for (var e = 0u; e < BLOCK; e++) {
            if i >= f.elements {
                break;
            }
            let amplitude = element_terms(task, f, i).amplitude;
            let x = cascades(task, f, device_irs[task.device_offset + i], i, amplitude);
            let next = mm_update(load_u(current, base + i), x, lambda, b);
            store_u(1u - current, base + i, next);
            block = add_products(block, x, next);
            i += WORKGROUP_SIZE;
        }
        sums = add_compensated(sums, block);
    }
    return workgroup_sum(lid, compensated_total(sums));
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
        let lambda = state.curvature * lambda_max(task, eta);
        let sums = streaming_pass(task, base, lid, state.current, lambda, coefficients(state, eta));
        state = broadcast(lid, judged(state, task, sums));
    }
    if lid == 0u {
        states[slot] = state;
    }
}

// An invocation's resident cascades, one array per amplitude: x[q][t] is entry q of element t's
// `Sums`. Laid out element-major (array<Sums, RESIDENT>) the arrays compile far slower on
// lavapipe: 153 s instead of 4 s at RESIDENT = 128.
alias ResidentCascades = array<array<vec2<f32>, RESIDENT>, SUMS>;

fn resident_cascades(x: ptr<function, ResidentCascades>, t: u32) -> Sums {
    var out: Sums;
    for (var q = 0u; q < SUMS; q++) {
        out[q] = (*x)[q][t];
    }
    return out;
}

// One MM iteration over an invocation's resident elements, from `source` into `dest`; returns
// its share of the sums of x_k u and each x_j u.
fn resident_pass(source: ptr<function, array<vec2<f32>, RESIDENT>>,
                 dest: ptr<function, array<vec2<f32>, RESIDENT>>,
                 x: ptr<function, ResidentCascades>,
                 count: u32, lambda: f32, b: Sums) -> Sums {
    var sums = zero_sums();
    for (var t = 0u; t < count; t++) {
        let x_t = resident_cascades(x, t);
        let next = mm_update((*source)[t], x_t, lambda, b);
        (*dest)[t] = next;
        sums = add_products(sums, x_t, next);
    }
    return sums;
}

// One MM step of `state` over an invocation's resident elements, from the iterate
// `state.current` names into the other; returns the invocation's share of the sums.
fn resident_mm_share(state: SlotState, task: PhaseTask,
                     u_0: ptr<function, array<vec2<f32>, RESIDENT>>,
                     u_1: ptr<function, array<vec2<f32>, RESIDENT>>,
                     x: ptr<function, ResidentCascades>, count: u32) -> Sums {
    let eta = 1.0 / state.ratio;
    let lambda = state.curvature * lambda_max(task, eta);
    let b = coefficients(state, eta);
    if state.current == 0u {
        return resident_pass(u_0, u_1, x, count, lambda, b);
    }
    return resident_pass(u_1, u_0, x, count, lambda, b);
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

// The state after a resident iteration whose invocation shares are `part`: invocation 0 adds
// them and judges the step, the others wait at one barrier on each side.
fn judged_resident(lid: u32, state: SlotState, task: PhaseTask, part: Sums) -> SlotState {
    let total = resident_total(lid, part);
    if lid == 0u {
        shared_state = judged(state, task, total);
    }
    return workgroupUniformLoad(&shared_state);
}

// How many of the elements lid, lid + WORKGROUP_SIZE, ... an invocation holds; the host keeps
// m ≤ RESIDENT · WORKGROUP_SIZE.
fn resident_count(lid: u32, m: u32) -> u32 {
    return min(select(0u, (m - 1u - lid) / WORKGROUP_SIZE + 1u, lid < m), RESIDENT);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn iterate_resident(@builtin(workgroup_id) wg: vec3<u32>,
                    @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let f = element_frame();
    let m = f.elements;
    let base = slot * m;
    var state = shared_load(lid, slot);
    if state.done == DONE {
        return;
    }
    let count = resident_count(lid, m);
    var x: ResidentCascades;
    // The two iterates; `state.current` names the one the state describes.
    var u_0: array<vec2<f32>, RESIDENT>;
    var u_1: array<vec2<f32>, RESIDENT>;
    let fresh = state.done == FRESH;
    var sums = zero_sums();
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        let a_k = device_irs[task.device_offset + i];
        let exact = element_terms(task, f, i);
        let x_t = cascades(task, f, a_k, i, exact.amplitude);
        for (var q = 0u; q < SUMS; q++) {
            x[q][t] = x_t[q];
        }
        if fresh {
            u_0[t] = start_iterate(task, f, a_k, base + i, i, exact);
            sums = add_products(sums, x_t, u_0[t]);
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
        let part = resident_mm_share(state, task, &u_0, &u_1, &x, count);
        state = judged_resident(lid, state, task, part);
    }
    // A stopped slot writes its phases; a running one parks its iterate for the next dispatch.
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        let u = select(u_1[t], u_0[t], state.current == 0u);
        if state.done == DONE {
            phases[base + i] = phase_turns(task, f, u, i);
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
    let f = element_frame();
    let current = states[slot].current;
    let m = f.elements;
    let first = wg.x * WORKGROUP_SIZE * params.elements_per_thread;
    for (var t = 0u; t < params.elements_per_thread; t++) {
        let i = first + t * WORKGROUP_SIZE + lid;
        if i >= m {
            break;
        }
        phases[slot * m + i] = phase_turns(task, f, load_u(current, slot * m + i), i);
    }
}

// ---------------------------------------------------------------------------------------
// The family search (PhaseMethod::Family; CPU twin: `src/backend/cpu/phase_family.rs`,
// docs/model.md, "The family search"), streaming: `start`, then `iterate_family` as often as
// the host likes, then `finish`. Every stationary point of the slot's ratio has the form
// u_i = e^{jφ} normalize(x̄_k,i − Σ_j t_j x̄_j,i): 2J + 1 real parameters
// p = (Re t_1, Im t_1, …, Re t_J, Im t_J, φ). A Gauss–Newton track on p leads, damped by
// Levenberg–Marquardt in the model's own metric; an adaptive MM step from the best iterate
// comes first (WARM_UP) and after every refused Gauss–Newton step. `states` holds the best
// iterate (its sums, ratio, iterations, curvature and the buffer holding it); `families` the
// track: its parameters, damping, ratio and the amplitudes with their Jacobian at its point.

const PARAMS: u32 = 2u * JAMMERS + 1u;
const TAU: f32 = 6.283185307179586;
// Columns of a family point: [0] the amplitudes (as `Sums`), [1 + a] their derivatives in p_a.
const COLUMNS: u32 = PARAMS + 1u;
alias Columns = array<Sums, COLUMNS>;
const MAX_COLUMNS: u32 = 2u * MAX_JAMMERS + 2u;
// CPU: `WARM_UP`, `FIRST_DAMPING`, `RELAX`, `MOST_DAMPING`.
const WARM_UP: u32 = 1u;
const FIRST_DAMPING: f32 = 1e-3;
const RELAX: f32 = 3.0;
const MOST_DAMPING: f32 = 1e12;
// CPU: `STEP_FLOOR` (1e-14 there). In f32 a floor below the rounding of the metric leaves
// the damped matrix indefinite wherever the metric is singular; this one is a few units of
// f32's rounding.
const STEP_FLOOR: f32 = 1e-6;

// The kind of a slot's next pass over its elements (WGSL reserves `pass`): an MM step from
// the best iterate, the track's first point (from the best iterate's parameters), or a
// Gauss–Newton trial.
const KIND_MM: u32 = 0u;
const KIND_TRACK_START: u32 = 1u;
const KIND_TRIAL: u32 = 2u;

// Twin: layout::FamilyState. Carried across `iterate_family` dispatches; all zero before the
// first (no track yet).
struct FamilyState {
    // The track point's columns, [column][amplitude] (entries past COLUMNS and SUMS unused).
    columns: array<array<vec2<f32>, MAX_JAMMERS + 1u>, MAX_COLUMNS>,
    // The track's parameters p (entries past PARAMS unused).
    p: array<f32, MAX_COLUMNS>,
    // The Levenberg–Marquardt damping μ.
    damping: f32,
    // The ratio at the track's point.
    ratio: f32,
    // 1 once the track has started.
    started: u32,
    // 1: the last Gauss–Newton trial was refused, so an MM step comes next.
    refused: u32,
}

@group(0) @binding(8) var<storage, read_write> families: array<FamilyState>;

var<workgroup> shared_family: FamilyState;
// The next pass's kind (KIND_*) and the parameters it evaluates, set by invocation 0.
var<workgroup> shared_kind: u32;
var<workgroup> shared_trial: array<f32, MAX_COLUMNS>;

fn track_columns(family: FamilyState) -> Columns {
    var c: Columns;
    for (var a = 0u; a < COLUMNS; a++) {
        for (var q = 0u; q < SUMS; q++) {
            c[a][q] = family.columns[a][q];
        }
    }
    return c;
}

// Invocation 0: the track's point is now one with columns `c`.
fn set_track_columns(c: Columns) {
    for (var a = 0u; a < COLUMNS; a++) {
        for (var q = 0u; q < SUMS; q++) {
            shared_family.columns[a][q] = c[a][q];
        }
    }
}

// The family parameters read off the best iterate: t_j = R s_j / s_k, φ = arg s_k (CPU:
// `parameters`).
fn parameters_of(state: SlotState) -> array<f32, MAX_COLUMNS> {
    var p: array<f32, MAX_COLUMNS>;
    let s_k = state.s_k;
    let scale = state.ratio / norm_sqr(s_k);
    for (var j = 0u; j < JAMMERS; j++) {
        let t = scale * mul(state.s_j[j], conj(s_k));
        p[2u * j] = t.x;
        p[2u * j + 1u] = t.y;
    }
    p[PARAMS - 1u] = atan2(s_k.y, s_k.x);
    return p;
}

// Element i of the family point with t_j = (p[2j], p[2j + 1]) and rotation e^{jφ}: u_i, with
// x_q u_i and x_q ∂u_i/∂p_a added to `columns` (CPU: `Point::at`). With g = x̄_k − Σ_j t_j x̄_j
// and u = g / |g|: ∂u/∂Re t_j = −i u Im(ū x̄_j) / |g|, ∂u/∂Im t_j = −i u Re(ū x̄_j) / |g|.
fn family_element(x: Sums, p: array<f32, MAX_COLUMNS>, rot: vec2<f32>,
                  columns: ptr<function, Columns>) -> vec2<f32> {
    var g = conj(x[0]);
    for (var j = 0u; j < JAMMERS; j++) {
        g -= mul(vec2<f32>(p[2u * j], p[2u * j + 1u]), conj(x[j + 1u]));
    }
    let r = length(g);
    if !(r > 0.0) {
        // A vanishing gradient: any phase will do, and none moves with p.
        (*columns)[0] = add_products((*columns)[0], x, rot);
        return rot;
    }
    let w = g / r;
    let u = mul(rot, w);
    let base = vec2<f32>(-u.y, u.x) / r; // i u / |g|
    (*columns)[0] = add_products((*columns)[0], x, u);
    for (var j = 0u; j < JAMMERS; j++) {
        let c = mul(conj(w), conj(x[j + 1u]));
        (*columns)[1u + 2u * j] = add_products((*columns)[1u + 2u * j], x, -c.y * base);
        (*columns)[2u + 2u * j] = add_products((*columns)[2u + 2u * j], x, -c.x * base);
    }
    return u;
}

// The family point at `p` into the buffer other than `current`: its columns, the direct links
// added to the amplitudes and the φ column ∂s_q/∂φ = i (s_q − c_q) formed from them.
fn family_pass(task: PhaseTask, base: u32, lid: u32, current: u32,
               p: array<f32, MAX_COLUMNS>) -> Columns {
    // Normalized: f32 cos and sin need not give a unit vector, and every u_i carries it.
    let rot = normalize(vec2<f32>(cos(p[PARAMS - 1u]), sin(p[PARAMS - 1u])));
    // Summed in blocks, the blocks compensated (see BLOCK); the φ column needs no sum.
    var part: array<Compensated, PARAMS>;
    for (var a = 0u; a < PARAMS; a++) {
        part[a] = zero_compensated();
    }
    let f = element_frame();
    var i = lid;
    while i < f.elements {
        var block: Columns;
        for (var a = 0u; a < COLUMNS; a++) {
            block[a] = zero_sums();
        }
        for (var e = 0u; e < BLOCK; e++) {
            if i >= f.elements {
                break;
            }
            let amplitude = element_terms(task, f, i).amplitude;
            let x = cascades(task, f, device_irs[task.device_offset + i], i, amplitude);
            store_u(1u - current, base + i, family_element(x, p, rot, &block));
            i += WORKGROUP_SIZE;
        }
        for (var a = 0u; a < PARAMS; a++) {
            part[a] = add_compensated(part[a], block[a]);
        }
    }
    var total: Columns;
    for (var a = 0u; a < PARAMS; a++) {
        total[a] = workgroup_sum(lid, compensated_total(part[a]));
    }
    return point_columns(task, total);
}

// A family point's columns from the workgroup's sums of the first PARAMS: the direct links
// added to the amplitudes, and the φ column formed from them.
fn point_columns(task: PhaseTask, sums: Columns) -> Columns {
    var total = sums;
    for (var q = 0u; q < SUMS; q++) {
        total[PARAMS][q] = vec2<f32>(-total[0][q].y, total[0][q].x);
    }
    total[0] = with_direct(task, total[0]);
    return total;
}

// Re(conj(A_q[a]) A_q[b]) for amplitude q's row A_q = (s_q, ∂s_q/∂p).
fn gram_entry(c: Columns, q: u32, a: u32, b: u32) -> f32 {
    return dot(c[a][q], c[b][q]);
}

// The unit eigenvector of the largest eigenvalue of [[p, q], [q, r]] (CPU: `top_eigenvector`).
fn top_eigenvector(p: f32, q: f32, r: f32) -> vec2<f32> {
    let half = 0.5 * (p - r);
    let lambda = 0.5 * (p + r) + sqrt(half * half + q * q);
    let u = vec2<f32>(q, lambda - p);
    let w = vec2<f32>(lambda - r, q);
    let v = select(w, u, length(u) >= length(w));
    let n = length(v);
    return select(vec2<f32>(1.0, 0.0), v / n, n > 0.0);
}

// The Gauss–Newton step from the track's point with damping μ (CPU: `Point::step`): z =
// D⁻¹(a, b)y with a + ib the device's row, D the damped denominator matrix and y the top
// eigenvector of (a, b)ᵀD⁻¹(a, b); the trial parameters p + z[1..] / z[0] go to
// `shared_trial`. False if D is not positive definite in f32 or the step is not finite.
fn family_step(family: FamilyState, noise: f32) -> bool {
    let c = track_columns(family);
    var d: array<array<f32, MAX_COLUMNS>, MAX_COLUMNS>;
    var metric_top = 0.0;
    for (var a = 0u; a < COLUMNS; a++) {
        for (var b = 0u; b <= a; b++) {
            var den = 0.0;
            for (var q = 1u; q < SUMS; q++) {
                den += gram_entry(c, q, a, b);
            }
            if a == 0u {
                den += select(0.0, noise, b == 0u);
            } else if b > 0u {
                let metric = den + gram_entry(c, 0u, a, b);
                den += family.damping * metric;
                if a == b {
                    metric_top = max(metric_top, metric);
                }
            }
            d[a][b] = den;
        }
    }
    let floor = STEP_FLOOR * metric_top + 1e-30;
    for (var a = 1u; a < COLUMNS; a++) {
        d[a][a] += floor;
    }
    // Cholesky D = LLᵀ in place (lower triangle).
    for (var j = 0u; j < COLUMNS; j++) {
        var pivot = d[j][j];
        for (var k = 0u; k < j; k++) {
            pivot -= d[j][k] * d[j][k];
        }
        if !(pivot > 0.0) {
            return false;
        }
        let l = sqrt(pivot);
        d[j][j] = l;
        for (var i = j + 1u; i < COLUMNS; i++) {
            var sum = d[i][j];
            for (var k = 0u; k < j; k++) {
                sum -= d[i][k] * d[j][k];
            }
            d[i][j] = sum / l;
        }
    }
    // D⁻¹a and D⁻¹b, a + ib the device's row: forward then back substitution, both at once.
    var w: array<vec2<f32>, MAX_COLUMNS>;
    for (var i = 0u; i < COLUMNS; i++) {
        var sum = c[i][0];
        for (var k = 0u; k < i; k++) {
            sum -= d[i][k] * w[k];
        }
        w[i] = sum / d[i][i];
    }
    for (var step = 0u; step < COLUMNS; step++) {
        let i = COLUMNS - 1u - step;
        var sum = w[i];
        for (var k = i + 1u; k < COLUMNS; k++) {
            sum -= d[k][i] * w[k];
        }
        w[i] = sum / d[i][i];
    }
    var aa = 0.0;
    var ab = 0.0;
    var bb = 0.0;
    for (var i = 0u; i < COLUMNS; i++) {
        aa += c[i][0].x * w[i].x;
        ab += c[i][0].x * w[i].y;
        bb += c[i][0].y * w[i].y;
    }
    let y = top_eigenvector(aa, ab, bb);
    let z0 = dot(w[0], y);
    var finite = true;
    for (var a = 0u; a < PARAMS; a++) {
        var next = family.p[a] + dot(w[a + 1u], y) / z0;
        if a == PARAMS - 1u {
            next -= TAU * round(next / TAU); // φ modulo one turn, as on the CPU
        }
        // NaN fails both comparisons; ±inf fails the second.
        finite = finite && next == next && abs(next) <= 3.0e38;
        shared_trial[a] = next;
    }
    return finite;
}

// Invocation 0: the kind of the slot's next pass, its parameters in `shared_trial` (CPU: the
// head of `search`'s loop). A trial the damped model cannot give raises the damping and asks again;
// past MOST_DAMPING only MM steps remain.
fn plan(state: SlotState, noise: f32) -> u32 {
    if state.iterations < WARM_UP {
        return KIND_MM;
    }
    if shared_family.started == 0u {
        shared_trial = parameters_of(state);
        return KIND_TRACK_START;
    }
    if shared_family.refused != 0u {
        return KIND_MM;
    }
    loop {
        if !(shared_family.damping <= MOST_DAMPING) {
            return KIND_MM;
        }
        if family_step(shared_family, noise) {
            return KIND_TRIAL;
        }
        shared_family.damping *= 4.0;
    }
    return KIND_MM;
}

// The best iterate after a pass into the other buffer that reached `sums` (ratio `ratio`):
// replaced if that is higher (CPU: `Best::offer`).
fn offered(state: SlotState, sums: Sums, ratio: f32) -> SlotState {
    var s = state;
    if ratio > state.ratio {
        set_sums(&s, sums);
        s.ratio = ratio;
        s.current = 1u - state.current;
    }
    return s;
}

// Invocation 0: the state after a family point (the track's first, or a trial) with
// `columns`. A trial that raises the track's ratio is taken, and the damping relaxes; one
// that does not raises the damping and asks for an MM step. A small gain at the best iterate
// ends the slot.
fn judged_point(state: SlotState, task: PhaseTask, kind: u32, columns: Columns) -> SlotState {
    let ratio = ratio_of(columns[0], task.noise);
    var s = offered(state, columns[0], ratio);
    s.iterations += 1u;
    if kind == KIND_TRACK_START {
        shared_family.started = 1u;
        shared_family.damping = FIRST_DAMPING;
        shared_family.p = shared_trial;
        shared_family.ratio = ratio;
        set_track_columns(columns);
    } else if ratio > shared_family.ratio {
        let gain = ratio - shared_family.ratio;
        shared_family.p = shared_trial;
        shared_family.ratio = ratio;
        set_track_columns(columns);
        shared_family.damping = max(shared_family.damping / RELAX, 1e-12);
        if gain <= params.tolerance * ratio && ratio >= s.ratio {
            s.done = DONE;
        }
    } else {
        shared_family.damping *= 4.0;
        shared_family.refused = 1u;
    }
    if s.iterations >= params.max_iterations {
        s.done = DONE;
    }
    return s;
}

// Invocation 0: the state after an adaptive MM step from the best iterate whose workgroup
// sums are `total` (CPU: the tail of `search`'s loop). At full curvature a step that gains
// nothing ends the slot; once the track has started, so does a small gain.
fn judged_mm(state: SlotState, task: PhaseTask, total: Sums) -> SlotState {
    let sums = with_direct(task, total);
    let ratio = ratio_of(sums, task.noise);
    var s = offered(state, sums, ratio);
    s.iterations += 1u;
    let improved = ratio >= state.ratio;
    if improved {
        s.curvature = max(0.5 * state.curvature, MIN_CURVATURE);
        if ratio - state.ratio <= params.tolerance * state.ratio && shared_family.started != 0u {
            s.done = DONE;
        }
    } else {
        s.curvature = min(4.0 * state.curvature, 1.0);
        if state.curvature >= 1.0 {
            s.done = DONE; // MM itself gains nothing: a fixed point
        }
    }
    shared_family.refused = 0u;
    if s.iterations >= params.max_iterations {
        s.done = DONE;
    }
    return s;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn iterate_family(@builtin(workgroup_id) wg: vec3<u32>,
                  @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let base = slot * params.elements;
    if lid == 0u {
        shared_family = families[slot];
    }
    var state = shared_load(lid, slot);
    for (var step = 0u; step < params.iterations_per_dispatch; step++) {
        if state.done != RUNNING {
            break;
        }
        if lid == 0u {
            shared_kind = plan(state, task.noise);
        }
        let kind = workgroupUniformLoad(&shared_kind);
        if kind == KIND_MM {
            let eta = 1.0 / state.ratio;
            let lambda = state.curvature * lambda_max(task, eta);
            let b = coefficients(state, eta);
            let sums = streaming_pass(task, base, lid, state.current, lambda, b);
            var next: SlotState;
            if lid == 0u {
                next = judged_mm(state, task, sums);
            }
            state = broadcast(lid, next);
        } else {
            let columns = family_pass(task, base, lid, state.current, shared_trial);
            var next: SlotState;
            if lid == 0u {
                next = judged_point(state, task, kind, columns);
            }
            state = broadcast(lid, next);
        }
    }
    if lid == 0u {
        states[slot] = state;
        families[slot] = shared_family;
    }
}

// One family point over an invocation's resident elements, its iterate into `dest`; returns
// the invocation's share of the columns (the φ column unset).
fn resident_family_pass(dest: ptr<function, array<vec2<f32>, RESIDENT>>,
                        x: ptr<function, ResidentCascades>, count: u32,
                        p: array<f32, MAX_COLUMNS>) -> Columns {
    let rot = normalize(vec2<f32>(cos(p[PARAMS - 1u]), sin(p[PARAMS - 1u])));
    var part: Columns;
    for (var a = 0u; a < COLUMNS; a++) {
        part[a] = zero_sums();
    }
    for (var t = 0u; t < count; t++) {
        (*dest)[t] = family_element(resident_cascades(x, t), p, rot, &part);
    }
    return part;
}

// Invocation 0: the workgroup's columns of a family point from the invocations' shares.
fn resident_columns(lid: u32, task: PhaseTask, part: Columns) -> Columns {
    var sums: Columns;
    for (var a = 0u; a < PARAMS; a++) {
        sums[a] = resident_total(lid, part[a]);
        workgroupBarrier();
    }
    return point_columns(task, sums);
}

// `iterate_family` for CPU adapters: each invocation holds its elements' cascades and both
// iterates in private arrays for the whole dispatch, as `iterate_resident` does. The host
// runs `start` before the first dispatch and `finish` after the last; a dispatch parks the
// best iterate in the buffer `state.current` names.
@compute @workgroup_size(WORKGROUP_SIZE)
fn iterate_family_resident(@builtin(workgroup_id) wg: vec3<u32>,
                           @builtin(local_invocation_index) lid: u32) {
    let slot = wg.x;
    if slot >= params.tasks {
        return;
    }
    let task = tasks[slot];
    let f = element_frame();
    let m = f.elements;
    let base = slot * m;
    if lid == 0u {
        shared_family = families[slot];
    }
    var state = shared_load(lid, slot);
    if state.done != RUNNING {
        return;
    }
    let count = resident_count(lid, m);
    var x: ResidentCascades;
    var u_0: array<vec2<f32>, RESIDENT>;
    var u_1: array<vec2<f32>, RESIDENT>;
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        let amplitude = element_terms(task, f, i).amplitude;
        let x_t = cascades(task, f, device_irs[task.device_offset + i], i, amplitude);
        for (var q = 0u; q < SUMS; q++) {
            x[q][t] = x_t[q];
        }
        if state.current == 0u {
            u_0[t] = u_even[base + i];
        } else {
            u_1[t] = u_odd[base + i];
        }
    }
    for (var step = 0u; step < params.iterations_per_dispatch; step++) {
        if state.done != RUNNING {
            break;
        }
        if lid == 0u {
            shared_kind = plan(state, task.noise);
        }
        let kind = workgroupUniformLoad(&shared_kind);
        var next: SlotState;
        if kind == KIND_MM {
            let share = resident_mm_share(state, task, &u_0, &u_1, &x, count);
            let total = resident_total(lid, share);
            if lid == 0u {
                next = judged_mm(state, task, total);
            }
        } else {
            let p = shared_trial;
            var part: Columns;
            if state.current == 0u {
                part = resident_family_pass(&u_1, &x, count, p);
            } else {
                part = resident_family_pass(&u_0, &x, count, p);
            }
            let columns = resident_columns(lid, task, part);
            if lid == 0u {
                next = judged_point(state, task, kind, columns);
            }
        }
        state = broadcast(lid, next);
    }
    for (var t = 0u; t < count; t++) {
        let i = lid + t * WORKGROUP_SIZE;
        store_u(state.current, base + i, select(u_1[t], u_0[t], state.current == 0u));
    }
    if lid == 0u {
        states[slot] = state;
        families[slot] = shared_family;
    }
}
