// The family search's resident kernel, after `shaders/phase_mm/resident.wgsl` and
// `track.wgsl`: `iterate_family_resident`, on the resident tiers.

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
            let share = resident_mm_share(state, task, &u_0, &u_1, &x, count, lid);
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
