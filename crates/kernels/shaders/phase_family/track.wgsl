// The family search (PhaseMethod::Family; CPU twin: `src/backend/cpu/phase_family.rs`,
// docs/model.md, "The family search"), after `shaders/phase_mm/slot.wgsl`: what its streaming
// and resident kernels share. Every stationary point of the slot's ratio has the form
// u_i = e^{jφ} normalize(x̄_k,i − Σ_j t_j x̄_j,i): 2J + 1 real parameters
// p = (Re t_1, Im t_1, …, Re t_J, Im t_J, φ). A Gauss–Newton track on p leads, damped by
// Levenberg–Marquardt in the model's own metric; an adaptive MM step from the best iterate
// comes first (WARM_UP) and after every refused Gauss–Newton step. `states` holds the best
// iterate (its sums, ratio, iterations, curvature and the buffer holding it); `families` the
// track: its parameters, damping, ratio and the amplitudes with their Jacobian at its point.
//
// Either kernel runs between the streaming `start` and `finish`: `iterate_family`
// (`streaming.wgsl`, after `shaders/phase_mm/streaming.wgsl`) on real GPUs and on arrays too
// large for a resident tier, `iterate_family_resident` (`resident.wgsl`, after
// `shaders/phase_mm/resident.wgsl`) on CPU adapters.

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
                den = select(den, interference(den, noise), b == 0u);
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
