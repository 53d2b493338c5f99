// GPU twin of `src/backend/cpu/phase_mm.rs`: per slot, Dinkelbach on the SINR ratio with the
// closed-form MM update and the λ_max of the rank-(1 + J) matrix, for J jammers. One
// workgroup per slot (task); the element loop and the inner products are split over the
// workgroup and reduced in shared memory. Host side: `src/backend/gpu/phase_mm.rs`; the
// structs mirror `src/backend/gpu/layout.rs`.
//
// This file is what every phase kernel shares: the slot's structs and bindings, λ_max, the
// MM update and the judging of a step. Each phase module is the prelude, `common.wgsl`, this
// file and its kernel's files:
// - `streaming.wgsl` (real GPUs): `start`, `iterate` as often as the host likes, `finish`;
//   every iteration streams u, a_k and a_j through storage buffers.
// - `resident.wgsl` (CPU adapters such as lavapipe, where a storage-buffer access is a
//   bounds-checked gather or scatter per lane and costs more than the arithmetic):
//   `iterate_resident` alone, each invocation's elements held in private arrays.
// - The family search (`shaders/phase_family/`), over either of the two.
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
// a_u enters only at the start (given phases) and at the end (θ_i = arg u_i − arg a_u[i]).

// The jammer entries of the structs shared with the host (`layout::MAX_JAMMERS`).
const MAX_JAMMERS: u32 = 4u;

// The amplitudes a slot tracks: [0] the device's s_k (or x_k), then each jammer's s_j (x_j).
const SUMS: u32 = JAMMERS + 1u;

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

// The practical update's phase levels θ_l = 2π l / LEVELS and its coarse stride (CPU:
// `model::amplitude::{LEVELS, COARSE}`); LEVEL_TURNS = 2^32 / LEVELS.
const LEVELS: u32 = 512u;

const COARSE: u32 = 16u;

const LEVEL_TURNS: u32 = 8388608u;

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
    // The elements' reflection law; under the practical one each element takes the best of
    // LEVELS levels (`practical_update`).
    law: AmplitudeLaw,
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
// values, so every new M, chunk or iteration count would pay a compile (docs/gpu-bench.md,
// "Tier choice").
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

var<workgroup> shared_state: SlotState;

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
    var jamming = 0.0;
    for (var j = 1u; j < SUMS; j++) {
        jamming += norm_sqr(s[j]);
    }
    return norm_sqr(s[0]) / interference(jamming, noise);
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
// storage buffer inside an element loop is a load per element, which costs lavapipe more
// than the frame (docs/gpu-bench.md, "Tier choice").
struct ElementFrame {
    elements: u32,
    elements_z: u32,
    near_field: u32,
    spacing_wavelengths: f32,
    jammer_offset: u32,
    jammer_stride: u32,
    law: AmplitudeLaw,
}

fn element_frame() -> ElementFrame {
    return ElementFrame(params.elements, params.elements_z, params.near_field,
                        params.spacing_wavelengths, params.jammer_offset, params.jammer_stride,
                        params.law);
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
// Under the practical law, either start is scaled by β of its phase (CPU: `Slot::iterate_of`,
// `Slot::co_phased`).
fn start_iterate(task: PhaseTask, f: ElementFrame, a_k: vec2<f32>, index: u32, i: u32,
                 exact: Exact) -> vec2<f32> {
    if task.has_init != 0u {
        let u = unit_from_turns(phases[index] + uav_turns(task, f, i, exact));
        if PRACTICAL_LAW && f.law.practical != 0u {
            return level_beta(f.law, phases[index]) * u;
        }
        return u;
    }
    // A direct link too weak for f32 next to the cascade leaves any common phase optimal.
    let c = length(task.c_k);
    let toward_direct = select(vec2<f32>(1.0, 0.0), task.c_k / c, c > 0.0);
    let r = length(a_k);
    let u = select(toward_direct, mul(toward_direct, a_k / r), r > 0.0);
    if PRACTICAL_LAW && f.law.practical != 0u {
        return level_beta(f.law, turns_of(u) - uav_turns(task, f, i, exact)) * u;
    }
    return u;
}

// β of a phase in turns, raised to at least 1e-30 so that the phase reads back from the
// iterate (CPU: the smallest positive amplitude).
fn level_beta(law: AmplitudeLaw, t: u32) -> f32 {
    return max(beta_of_turns(law, t), 1e-30);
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

// ω = λ_max v + η x̄_k s_k − Σ_j x̄_j s_j of one element, with b[0] = η s_k and b[j] = s_j.
fn mm_omega(v: vec2<f32>, x: Sums, lambda: f32, b: Sums) -> vec2<f32> {
    var omega = lambda * v + mul(conj(x[0]), b[0]);
    for (var j = 1u; j < SUMS; j++) {
        omega -= mul(conj(x[j]), b[j]);
    }
    return omega;
}

// One element of the MM update under the ideal law: u_i = ω_i / |ω_i| (a zero ω keeps v).
fn mm_update(v: vec2<f32>, x: Sums, lambda: f32, b: Sums) -> vec2<f32> {
    let omega = mm_omega(v, x, lambda, b);
    let r = length(omega);
    return select(v, omega / r, r > 0.0);
}

// The reflection coefficient β(θ_l) e^{jθ_l} of level l.
fn level_u(law: AmplitudeLaw, l: u32) -> vec2<f32> {
    let t = l * LEVEL_TURNS;
    return level_beta(law, t) * unit_from_turns(t);
}

// One element of the MM update under the practical law (CPU: `best_reflection`): the level u
// that maximizes 2 Re(conj(ω) u) − λ|u|², ω taken out of the UAV's frame by `rot` =
// a_u[i] / |a_u[i]|; the coarse levels first, then the best one's neighbours; v is kept
// unless a level scores higher.
fn practical_update(v: vec2<f32>, omega: vec2<f32>, lambda: f32, rot: vec2<f32>,
                    law: AmplitudeLaw) -> vec2<f32> {
    let w = mul(omega, conj(rot));
    var best = -3.0e38;
    var best_l = 0u;
    for (var l = 0u; l < LEVELS; l += COARSE) {
        let u = level_u(law, l);
        let score = 2.0 * dot(w, u) - lambda * dot(u, u);
        if score > best {
            best = score;
            best_l = l;
        }
    }
    let centre = best_l;
    for (var d = 1u; d < COARSE; d++) {
        for (var side = 0u; side < 2u; side++) {
            let l = select((centre + LEVELS - d) % LEVELS, (centre + d) % LEVELS, side == 0u);
            let u = level_u(law, l);
            let score = 2.0 * dot(w, u) - lambda * dot(u, u);
            if score > best {
                best = score;
                best_l = l;
            }
        }
    }
    if best > 2.0 * dot(omega, v) - lambda * dot(v, v) {
        return mul(rot, level_u(law, best_l));
    }
    return v;
}

// One element's MM update, either law: element i of `task`, iterate v, cascades x. The
// practical law's update is compiled into the streaming modules only (`PRACTICAL_LAW`, from
// the prelude); the host runs the resident kernels under the ideal law alone.
fn element_update(task: PhaseTask, f: ElementFrame, i: u32, v: vec2<f32>, x: Sums,
                  lambda: f32, b: Sums) -> vec2<f32> {
    if !PRACTICAL_LAW || f.law.practical == 0u {
        return mm_update(v, x, lambda, b);
    }
    let rot = unit_from_turns(uav_turns(task, f, i, element_terms(task, f, i)));
    return practical_update(v, mm_omega(v, x, lambda, b), lambda, rot, f.law);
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
