// The resident phase kernel (CPU adapters such as lavapipe), after `slot.wgsl`:
// `iterate_resident` alone, compiled per tier (the prelude's `WORKGROUP_SIZE` and
// `RESIDENT`). Each invocation keeps its ≤ RESIDENT elements of x_k, x_j and of two iterates
// in private arrays for a whole dispatch; a slot the host marks FRESH is started in the same
// dispatch, and a slot that stops writes its phases at once, so storage buffers are touched
// once per dispatch, not once per iteration. A slot still running at the end of a dispatch
// parks its iterate in `u_even`/`u_odd` for the next one. The family search's resident
// kernel (`shaders/phase_family/resident.wgsl`) takes its MM step from here.

// An invocation's resident cascades, one array per amplitude: x[q][t] is entry q of element t's
// `Sums`. Laid out element-major (array<Sums, RESIDENT>) the arrays compile many times
// slower on lavapipe (docs/gpu-bench.md, "Tier choice").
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
                 count: u32, lambda: f32, b: Sums, task: PhaseTask, lid: u32) -> Sums {
    let f = element_frame();
    var sums = zero_sums();
    for (var t = 0u; t < count; t++) {
        let x_t = resident_cascades(x, t);
        let next = element_update(task, f, lid + t * WORKGROUP_SIZE, (*source)[t], x_t,
                                  lambda, b);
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
                     x: ptr<function, ResidentCascades>, count: u32, lid: u32) -> Sums {
    let eta = 1.0 / state.ratio;
    let lambda = state.curvature * lambda_max(task, eta);
    let b = coefficients(state, eta);
    if state.current == 0u {
        return resident_pass(u_0, u_1, x, count, lambda, b, task, lid);
    }
    return resident_pass(u_1, u_0, x, count, lambda, b, task, lid);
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
        let part = resident_mm_share(state, task, &u_0, &u_1, &x, count, lid);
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
