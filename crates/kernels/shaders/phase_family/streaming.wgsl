// The family search's streaming kernel, after `shaders/phase_mm/streaming.wgsl` and
// `track.wgsl`: `iterate_family` in place of `iterate`, every pass streaming the iterate and
// the responses through storage buffers.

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
