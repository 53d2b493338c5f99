// The streaming phase kernels (real GPUs), after `slot.wgsl`: `start` (u from the start
// phases, s_k, s_j, ratio), then `iterate` as often as the host likes (each runs up to
// `iterations_per_dispatch` iterations of every unfinished slot, keeping its state in
// `states` and its iterate in `u_even`/`u_odd`), then `finish` (phases in fixed-point turns).
// Every iteration streams u, a_k and a_j through storage buffers. The family search's
// streaming kernel (`shaders/phase_family/streaming.wgsl`) takes its MM step from here.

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
            let next = element_update(task, f, i, load_u(current, base + i), x, lambda, b);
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
