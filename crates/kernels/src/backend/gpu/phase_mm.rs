//! Host side of `crates/kernels/shaders/phase_mm/` and `crates/kernels/shaders/phase_family/` (CPU twins:
//! `backend/cpu/phase_mm.rs`, `backend/cpu/phase_family.rs`).
//!
//! Two kernels run the same iterations ([`PhaseKernel`]): real GPUs stream every iteration
//! through storage buffers (`start`, `iterate`, `finish`); CPU adapters such as lavapipe run
//! `iterate_resident`, which keeps each invocation's elements in private arrays for a whole
//! dispatch, compiled per [`ResidentTier`] on first use. Arrays larger than the largest tier
//! the adapter allows stream on any adapter. The family search ([`PhaseMethod::Family`]) runs
//! `iterate_family` in place of `iterate`, with the Gauss–Newton track of each slot in a
//! [`FamilyState`]; CPU adapters run its resident twin `iterate_family_resident` on the same
//! tiers, between the streaming kernels' `start` and `finish`, up to
//! [`FAMILY_RESIDENT_MAX_ELEMENTS`].
//!
//! When the responses of all sources fit one binding, a dispatch serves tasks of every device;
//! otherwise tasks are grouped by device (a dispatch binds one device's response and the
//! jammers'). The kernels are compiled for the scenario's number of jammers J (the
//! [`ShaderVariant`]'s `JAMMERS`; the streaming kernels for J = 1 are compiled with the
//! context, every other variant on first use). Either way they are chunked so that the two iterate buffers and the phases of
//! a chunk each fit one binding.
//! Per chunk: one submission of `start`, ⌈max_iterations / iterations_per_dispatch⌉
//! `iterate` dispatches and `finish` (resident: the states marked fresh, then at least one
//! `iterate_resident` dispatch), and one readback; nothing is read between iterations.
//! Slots that have stopped return at once from the remaining dispatches.

use std::sync::Mutex;
use std::time::Instant;

use num_complex::Complex64;
use rayon::prelude::*;

use super::buffers::{PhaseBuffers, Reusable, bind, bind_range, words};
use super::context::{Context, DeviceLimits};
use super::layout::{
    AmplitudeLaw, FamilyState, MAX_JAMMERS, NearField, PhaseParams, PhaseTask as TaskTwin,
    SLOT_FRESH, SlotState, Steering,
};
use super::layout::{radians_to_turns, turns_to_radians};
use super::responses::{Responses, SourceBuffers, too_large};
use super::shaders::{PhaseKernel, RESIDENT_TIERS, ResidentTier, ShaderVariant, WORKGROUP_SIZE};
use super::workspace::Workspace;
use crate::backend::cpu::mm_slot::Spectrum;
use crate::backend::kernels::{AUTO_MM_STEPS, auto_in_two_passes};
use crate::backend::{PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask};
use crate::error::{Error, Result};
use crate::model::Links;
use crate::model::channel::Source;
use crate::scenario::IrsChannel;

/// Elements per invocation in `finish`.
const FINISH_ELEMENTS_PER_THREAD: u32 = 16;
/// Element updates one workgroup performs per `iterate` dispatch, about: keeps each
/// dispatch short on any device, while small arrays still run all iterations in one.
const UPDATES_PER_DISPATCH: u32 = 1 << 22;
/// The same for `iterate_resident` (CPU adapters, no display watchdog): a dispatch boundary
/// costs it a park and a reload of the iterate, about two iterations.
const RESIDENT_UPDATES_PER_DISPATCH: u32 = 1 << 26;

/// The largest M the family search runs `iterate_family_resident` on (CPU adapters); above it
/// the streaming `iterate_family` runs, as on real GPUs.
///
/// It is the largest array on which the resident kernel has been seen to agree with the
/// CPU's f64 search; on the next tier up it did not, in one preset, for a reason not yet
/// understood, while the streaming kernel agrees there (`docs/gpu-bench.md`, "Tier choice").
pub const FAMILY_RESIDENT_MAX_ELEMENTS: usize = 1 << 16;

/// Whether the device can run `tier` with `jammers` jammers: its invocations, and its
/// workgroup memory.
fn fits(tier: &ResidentTier, limits: &DeviceLimits, jammers: usize) -> bool {
    tier.workgroup_size <= limits.invocations_per_workgroup
        && tier.workgroup_bytes(jammers) <= limits.workgroup_storage_bytes as u64
}

/// The resident tier a phase update over `m` elements with `jammers` jammers runs on, if any.
pub(super) fn tier(context: &Context, m: usize, jammers: usize) -> Option<ResidentTier> {
    if context.phase_kernel != PhaseKernel::Resident {
        return None;
    }
    RESIDENT_TIERS
        .into_iter()
        .find(|t| t.capacity() >= m && fits(t, &context.limits, jammers))
}

/// The pipeline of `entry` in `variant`. The context compiled plain and adaptive MM's
/// streaming kernels for one jammer; every other variant (the family search's included) is
/// compiled on its first use and kept.
fn pipeline(
    context: &Context,
    variant: ShaderVariant,
    entry: &'static str,
) -> wgpu::ComputePipeline {
    if variant == ShaderVariant::phase(None, false, 1)
        && let Some(pipeline) = context.phase_mm.pipeline(entry)
    {
        return pipeline.clone();
    }
    let label = variant.label(entry);
    let mut cache = context.variants.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, pipeline)) = cache.iter().find(|(l, _)| *l == label) {
        return pipeline.clone();
    }
    let pipeline = context
        .phase_mm
        .specialized(&context.device, &label, &variant.source(), entry);
    cache.push((label, pipeline.clone()));
    pipeline
}

/// Where the time of a GPU phase update went (the benchmark's device-only figure).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseProfile {
    /// Wall time of the `iterate` submissions, from submit until the device is idle.
    pub iterate_s: f64,
    /// Wall time of the whole call.
    pub total_s: f64,
}

/// No IRS: nothing to optimize, the ratio of the direct links (as the CPU backend).
fn direct_only(links: &Links, task: &PhaseTask) -> PhaseOutcome {
    let g_k = links
        .direct(Source::Device(task.device), &task.position)
        .norm_sqr();
    let jamming: f64 = links
        .jammer_sources()
        .zip(&links.jammer_power_w)
        .map(|(j, p)| p * links.direct(j, &task.position).norm_sqr())
        .sum();
    PhaseOutcome {
        phases: Vec::new(),
        ratio: links.sinr(1.0, g_k, jamming),
        iterations: 0,
    }
}

/// The shader's view of one task, all formed in f64, and the factor that turns the ratio
/// the shader reports back into g_k / (Σ_j p_j g_j + σ²).
///
/// f32 holds only about 1e-38 to 3e38, while the scenario's ranges admit amplitudes from
/// 1e-20 to 1e20 and noise from −250 to 100 dBm, so nothing is sent in absolute units (nor
/// σ-scaled: g/σ² reaches 1e80). The numerator (device at 1 W) is scaled by t so that its
/// largest possible amplitude |h_k| + α_k M is 1, the denominator by u so that
/// Σ_j (|h_j| + α_j M)² + σ² is 1 (jammer amplitudes times √p_j): every amplitude the shader
/// sees is at most 1 and its noise term u²σ² is in (0, 1]. The ratio is then (t/u)² times
/// the true one, and the MM iterates are unchanged, since Dinkelbach's surrogate only scales
/// by u² (with η scaled by (u/t)²).
fn task_twin(links: &Links, responses: &Responses, task: &PhaseTask) -> (TaskTwin, f64) {
    let k = task.device;
    let devices = responses.devices;
    let jammers = links.jammer_count();
    let m = responses.elements as f64;
    let (steering, dist) = Steering::toward(&links.irs, &task.position);
    let irs_uav = links.ref_gain.sqrt() / dist;
    let h_k = links.direct(Source::Device(k), &task.position);
    let cascade_k = responses.rms[k] * irs_uav;
    // Each jammer's direct link and cascade amplitude, times √p_j.
    let jam: Vec<(Complex64, f64)> = (0..jammers)
        .map(|j| {
            let p = links.jammer_power_w[j].sqrt();
            let h_j = links.direct(Source::Jammer(j), &task.position) * p;
            (h_j, responses.rms[devices + j] * irs_uav * p)
        })
        .collect();
    // The shader's per-element amplitudes D / d_i reach at most this (1 in the far field).
    let bound = links.irs.amplitude_bound(&task.position);
    let unit = |largest: f64| if largest > 0.0 { 1.0 / largest } else { 1.0 };
    let t = unit(h_k.norm() + cascade_k * bound * m);
    let jamming_bound: f64 = jam
        .iter()
        .map(|(h, c)| (h.norm() + c * bound * m).powi(2))
        .sum();
    let u = unit(links.interference_w(jamming_bound).sqrt());
    let alpha_k = cascade_k * t;
    let alpha_j: Vec<f64> = jam.iter().map(|(_, c)| c * u).collect();
    let (gram_k, gram_j, gram_cross) = match links.irs.channel {
        IrsChannel::FarField => (
            responses.norm[k],
            responses.jammer_gram.clone(),
            responses.cross.iter().map(|c| c[k]).collect(),
        ),
        IrsChannel::NearField => near_field_gram(links, responses, k, &task.position),
    };
    // In the shader's frame x_j = α_j r_i conj(a_j[i]): G_ab = α_a α_b Σ r² conj(a_a) a_b.
    let gram = nalgebra::DMatrix::from_fn(jammers, jammers, |a, b| {
        gram_j[a][b] * (alpha_j[a] * alpha_j[b])
    });
    let cross = nalgebra::DVector::from_fn(jammers, |a, _| gram_cross[a] * (alpha_j[a] * alpha_k));
    let spectrum = Spectrum::from_gram(&gram, &cross, alpha_k * alpha_k * gram_k);
    let lanes = |values: &[f64]| -> [f32; MAX_JAMMERS] {
        std::array::from_fn(|j| values.get(j).copied().unwrap_or(0.0) as f32)
    };
    let c_k = h_k * t;
    let twin = TaskTwin {
        steering,
        near: NearField::toward(&links.irs, &task.position),
        has_init: (task.init.len() == responses.elements) as u32,
        c_k: [c_k.re as f32, c_k.im as f32],
        c_j: std::array::from_fn(|j| match jam.get(j) {
            Some((h, _)) => [(h.re * u) as f32, (h.im * u) as f32],
            None => [0.0; 2],
        }),
        alpha_k: alpha_k as f32,
        device_offset: 0,
        noise: (links.noise_floor_w() * u * u) as f32,
        rest: spectrum.rest as f32,
        alpha_j: lanes(&alpha_j),
        eigenvalues: lanes(&spectrum.alpha),
        weights: lanes(&spectrum.weight),
    };
    (twin, (u / t).powi(2))
}

/// The Gram entries of the uploaded responses weighted by the UAV's per-element amplitudes
/// r_i = D / d_i (the phases of a_u cancel in all of them), in f64: Σ r_i²|a_k[i]|²,
/// Σ r_i² conj(a_a[i]) a_b[i] for each pair of jammers and Σ r_i² conj(a_j[i]) a_k[i] for
/// each jammer. O(J² M) per task, no square root or trigonometry.
fn near_field_gram(
    links: &Links,
    responses: &Responses,
    k: usize,
    uav: &[f64; 3],
) -> (f64, Vec<Vec<Complex64>>, Vec<Complex64>) {
    let irs = &links.irs;
    let jammers = links.jammer_count();
    let dist_sq = crate::geometry::distance(uav, &irs.position).powi(2);
    let r_k = responses.rms[k];
    let r_j: Vec<f64> = (0..jammers)
        .map(|j| responses.rms[responses.devices + j])
        .collect();
    let device = links.source_irs(Source::Device(k));
    let zero = Complex64::new(0.0, 0.0);
    let mut norm_k = 0.0;
    let mut gram = vec![vec![zero; jammers]; jammers];
    let mut cross = vec![zero; jammers];
    let mut a_j = vec![zero; jammers];
    for (i, h_k) in device.iter().enumerate() {
        let e = irs.element(i / irs.elements_z, i % irs.elements_z);
        let weight = dist_sq / crate::geometry::distance(uav, &e).powi(2);
        let a_k = h_k / r_k;
        for (j, a) in a_j.iter_mut().enumerate() {
            *a = links.jammer_irs[j][i] / r_j[j];
        }
        norm_k += weight * a_k.norm_sqr();
        for a in 0..jammers {
            cross[a] += weight * a_j[a].conj() * a_k;
            for b in 0..jammers {
                gram[a][b] += weight * a_j[a].conj() * a_j[b];
            }
        }
    }
    (norm_k, gram, cross)
}

/// How many steps before [`AUTO_MM_STEPS`] the GPU's `auto` already hands a slot over: f32
/// MM stops a step or two apart from f64 MM on slots near its tolerance (one stopped at 23
/// where the CPU's ran on, 0.03 dB short, in setup (b), M = 2 400, near field).
const AUTO_GPU_MARGIN: u32 = 4;

pub(super) fn run(
    context: &Context,
    workspace: &Mutex<Workspace>,
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
    mut profile: Option<&mut PhaseProfile>,
) -> Result<Vec<PhaseOutcome>> {
    let settings = &settings.under_law(links);
    if settings.method == PhaseMethod::Auto {
        // The family stage runs on the host in f64: the family kernel started from given
        // phases (not co-phasing) ended up to 38 dB below the f64 search on a random case
        // (M = 4 096), a fault of that kernel not yet found. Slots whose f32 MM stopped up to
        // AUTO_GPU_MARGIN steps before the cap are handed over too.
        let handover_at = AUTO_MM_STEPS.saturating_sub(AUTO_GPU_MARGIN);
        return auto_in_two_passes(
            tasks,
            settings,
            handover_at,
            |t, s| run(context, workspace, links, t, s, profile.as_deref_mut()),
            |t, s| Ok(crate::backend::cpu::phase::solve_slots(links, t, s)),
        );
    }
    let started = Instant::now();
    let k_devices = links.devices.len();
    if let Some(t) = tasks.iter().find(|t| t.device >= k_devices) {
        return Err(Error::invalid(
            "phase task device",
            t.device,
            format!("< {k_devices} (the scenario's devices)"),
        ));
    }
    let m = links.elements();
    if m == 0 || tasks.is_empty() {
        return Ok(tasks.iter().map(|t| direct_only(links, t)).collect());
    }
    let limit = context.limits.binding_bytes;
    let iterate_bytes = 8 * m as u64;
    if iterate_bytes > limit {
        return Err(too_large(
            "phase_mm: one slot's iterate",
            iterate_bytes,
            limit,
        ));
    }
    let mut workspace = workspace.lock().unwrap_or_else(|p| p.into_inner());
    let workspace = &mut *workspace;
    let responses = Responses::of(&mut workspace.responses, links)?;
    let (mut twins, ratio_scale): (Vec<TaskTwin>, Vec<f64>) =
        tasks.iter().map(|t| task_twin(links, responses, t)).unzip();
    let jammers = links.jammer_count();
    let first_jammer = responses.devices;
    let irs = responses.by_source(context, links)?;
    let shared = irs.shared();
    if shared {
        for (twin, task) in twins.iter_mut().zip(tasks) {
            twin.device_offset = irs.locate(task.device).1 as u32;
        }
    }
    let call = Call {
        context,
        links,
        tasks,
        settings,
        m,
        irs,
        jammers,
        first_jammer,
        twins: &twins,
        ratio_scale: &ratio_scale,
        kernels: Kernels::compile(context, m, jammers, settings, !links.amplitude.is_ideal())?,
    };
    let tasks_per_chunk = tasks_per_chunk(context, m);
    // A stable grouping by device; results go back to the callers' order.
    let mut order: Vec<usize> = (0..tasks.len()).collect();
    order.sort_by_key(|&i| tasks[i].device);
    let mut outcomes: Vec<Option<PhaseOutcome>> = vec![None; tasks.len()];
    let mut begin = 0;
    while begin < order.len() {
        let dev = tasks[order[begin]].device;
        let mut end = begin;
        while end < order.len()
            && end - begin < tasks_per_chunk
            && (shared || tasks[order[end]].device == dev)
        {
            end += 1;
        }
        let chunk = &order[begin..end];
        let done = call.run_chunk(
            &mut workspace.phase,
            &mut workspace.staging,
            chunk,
            dev,
            profile.as_deref_mut(),
        )?;
        for (&i, outcome) in chunk.iter().zip(done) {
            outcomes[i] = Some(outcome);
        }
        begin = end;
    }
    if let Some(p) = profile {
        p.total_s += started.elapsed().as_secs_f64();
    }
    Ok(outcomes
        .into_iter()
        .map(|o| o.expect("every task is in one chunk"))
        .collect())
}

/// Tasks per chunk: as many as keep each of a chunk's bindings within the device's limit
/// and its grid within one dimension.
fn tasks_per_chunk(context: &Context, m: usize) -> usize {
    let per_task = [
        8 * m as u64,                    // u_even, u_odd
        4 * m as u64,                    // phases
        size_of::<TaskTwin>() as u64,    // tasks
        size_of::<SlotState>() as u64,   // states
        size_of::<FamilyState>() as u64, // families
    ];
    per_task
        .iter()
        .map(|&bytes| context.limits.binding_bytes / bytes)
        .min()
        .unwrap_or(0)
        .min(context.limits.workgroups_per_dimension as u64) as usize
}

/// The pipelines a call runs.
enum Pipelines {
    /// Plain and adaptive MM on a resident tier: `iterate_resident` alone.
    Resident(wgpu::ComputePipeline),
    /// Otherwise `start`, the iterate kernel and `finish`.
    Streaming([wgpu::ComputePipeline; 3]),
}

/// The pipelines of one call, and how its iterations are split into dispatches.
struct Kernels {
    pipelines: Pipelines,
    /// Iterations per dispatch, and iterate dispatches per chunk.
    per_dispatch: u32,
    dispatches: u32,
    /// `finish` workgroups per slot.
    finish_workgroups: u32,
}

impl Kernels {
    fn compile(
        context: &Context,
        m: usize,
        jammers: usize,
        settings: &PhaseSettings,
        practical: bool,
    ) -> Result<Kernels> {
        let family = settings.method == PhaseMethod::Family;
        // The practical law's update is in the streaming modules only (`PRACTICAL_LAW`).
        let held = tier(context, m, jammers)
            .filter(|_| !practical)
            .filter(|_| !family || m <= FAMILY_RESIDENT_MAX_ELEMENTS);
        // The family search's resident kernel leaves the start and the phases to the streaming
        // kernels' `start` and `finish`.
        let streaming_variant = ShaderVariant::phase(None, false, jammers);
        let resident = held.filter(|_| !family).map(|t| {
            pipeline(
                context,
                ShaderVariant::phase(Some(t), false, jammers),
                "iterate_resident",
            )
        });
        let pipelines = match resident {
            Some(pipeline) => Pipelines::Resident(pipeline),
            None => Pipelines::Streaming(if family {
                let iterate = match held {
                    Some(_) => "iterate_family_resident",
                    None => "iterate_family",
                };
                [
                    pipeline(context, streaming_variant, "start"),
                    pipeline(context, ShaderVariant::phase(held, true, jammers), iterate),
                    pipeline(context, streaming_variant, "finish"),
                ]
            } else {
                ["start", "iterate", "finish"].map(|e| pipeline(context, streaming_variant, e))
            }),
        };
        context.failure("phase_mm: compiling the kernels")?;
        let budget = context.updates_per_dispatch.unwrap_or(if held.is_some() {
            RESIDENT_UPDATES_PER_DISPATCH
        } else {
            UPDATES_PER_DISPATCH
        });
        let per_dispatch = (budget / m as u32).clamp(1, settings.max_iterations.max(1));
        let mut dispatches = settings.max_iterations.div_ceil(per_dispatch);
        if let Pipelines::Resident(_) = pipelines {
            // The resident kernel also starts the slots and writes their phases.
            dispatches = dispatches.max(1);
        }
        Ok(Kernels {
            pipelines,
            per_dispatch,
            dispatches,
            finish_workgroups: (m as u32).div_ceil(WORKGROUP_SIZE * FINISH_ELEMENTS_PER_THREAD),
        })
    }
}

/// What every chunk of one call shares.
struct Call<'a> {
    context: &'a Context,
    links: &'a Links,
    tasks: &'a [PhaseTask],
    settings: &'a PhaseSettings,
    m: usize,
    irs: &'a SourceBuffers,
    jammers: usize,
    /// The source index of jammer 0.
    first_jammer: usize,
    twins: &'a [TaskTwin],
    ratio_scale: &'a [f64],
    kernels: Kernels,
}

/// The bytes of a chunk's bindings.
struct ChunkBytes {
    tasks: u64,
    states: u64,
    families: u64,
    /// Each of `u_even` and `u_odd`.
    iterates: u64,
    phases: u64,
}

impl Call<'_> {
    /// The tasks `chunk` (indices into `tasks`, all of device `dev` unless the responses
    /// share one binding): uploaded, iterated, and read back.
    fn run_chunk(
        &self,
        buffers: &mut PhaseBuffers,
        staging: &mut Reusable,
        chunk: &[usize],
        dev: usize,
        profile: Option<&mut PhaseProfile>,
    ) -> Result<Vec<PhaseOutcome>> {
        let context = self.context;
        let bytes = self.upload(buffers, chunk);
        let bind_group = self.bind_group(buffers, &bytes, dev);
        let (iterate, finish) = self.encode(buffers, &bind_group, chunk.len());
        let queue = &context.queue;
        if let Some(p) = profile {
            context.wait("phase_mm.start")?;
            let t = Instant::now();
            queue.submit([iterate.finish()]);
            context.wait("phase_mm.iterate")?;
            p.iterate_s += t.elapsed().as_secs_f64();
        } else {
            queue.submit([iterate.finish()]);
        }
        let m = self.m;
        let done = context.read_back(
            staging,
            finish,
            &[
                (buffers.states.get(), bytes.states),
                (buffers.phases.get(), bytes.phases),
            ],
            |parts| {
                let states = words::<SlotState>(parts[0]);
                let turns = words::<u32>(parts[1]);
                turns
                    .par_chunks(m)
                    .zip(states.par_iter())
                    .zip(chunk.par_iter())
                    .map(|((turns, state), &i)| PhaseOutcome {
                        phases: turns.iter().map(|&t| turns_to_radians(t)).collect(),
                        ratio: state.ratio as f64 * self.ratio_scale[i],
                        iterations: state.iterations,
                    })
                    .collect()
            },
        )?;
        context.failure("phase_mm")?;
        Ok(done)
    }

    /// Uploads a chunk's tasks, its start phases (where given), a fresh family track (the
    /// family search) and the params, and sizes its other buffers.
    fn upload(&self, buffers: &mut PhaseBuffers, chunk: &[usize]) -> ChunkBytes {
        let (device, queue) = (&self.context.device, &self.context.queue);
        let limit = self.context.limits.binding_bytes;
        let (m, count) = (self.m, chunk.len());
        let chunk_twins: Vec<TaskTwin> = chunk.iter().map(|&i| self.twins[i]).collect();
        let bytes = ChunkBytes {
            tasks: (count * size_of::<TaskTwin>()) as u64,
            states: (count * size_of::<SlotState>()) as u64,
            families: (count * size_of::<FamilyState>()) as u64,
            iterates: count as u64 * 8 * m as u64,
            phases: (count * m * 4) as u64,
        };
        queue.write_buffer(
            buffers.tasks.ensure(device, bytes.tasks, limit),
            0,
            bytemuck::cast_slice(&chunk_twins),
        );
        buffers.states.ensure(device, bytes.states, limit);
        buffers.families.ensure(device, bytes.families, limit);
        if self.settings.method == PhaseMethod::Family {
            queue.write_buffer(
                buffers.families.get(),
                0,
                bytemuck::cast_slice(&vec![FamilyState::default(); count]),
            );
        }
        buffers.u_even.ensure(device, bytes.iterates, limit);
        buffers.u_odd.ensure(device, bytes.iterates, limit);
        buffers.phases.ensure(device, bytes.phases, limit);
        if chunk_twins.iter().any(|t| t.has_init != 0) {
            self.upload_start_phases(buffers, chunk);
        }
        let params = self.params(count);
        queue.write_buffer(
            buffers
                .params
                .ensure(device, size_of::<PhaseParams>() as u64, u64::MAX),
            0,
            bytemuck::bytes_of(&params),
        );
        bytes
    }

    /// The given start phases of a chunk's tasks, in fixed-point turns.
    fn upload_start_phases(&self, buffers: &mut PhaseBuffers, chunk: &[usize]) {
        let m = self.m;
        buffers.phase_turns.resize(chunk.len() * m, 0);
        buffers
            .phase_turns
            .par_chunks_mut(m)
            .zip(chunk)
            .for_each(|(out, &i)| {
                if self.tasks[i].init.len() == m {
                    for (o, &t) in out.iter_mut().zip(&self.tasks[i].init) {
                        *o = radians_to_turns(t);
                    }
                }
            });
        self.context.queue.write_buffer(
            buffers.phases.get(),
            0,
            bytemuck::cast_slice(&buffers.phase_turns),
        );
    }

    /// The params of a chunk of `count` tasks.
    fn params(&self, count: usize) -> PhaseParams {
        let (links, settings) = (self.links, self.settings);
        PhaseParams {
            elements: self.m as u32,
            elements_z: links.irs.elements_z as u32,
            tasks: count as u32,
            max_iterations: settings.max_iterations,
            iterations_per_dispatch: self.kernels.per_dispatch,
            tolerance: settings.tolerance as f32,
            elements_per_thread: FINISH_ELEMENTS_PER_THREAD,
            jammer_offset: if self.irs.shared() {
                self.irs.locate(self.first_jammer).1 as u32
            } else {
                0
            },
            jammer_stride: self.irs.padded as u32,
            near_field: (links.irs.channel == IrsChannel::NearField) as u32,
            spacing_wavelengths: (links.irs.spacing_m / links.irs.wavelength_m) as f32,
            adaptive: (settings.method == PhaseMethod::Adaptive) as u32,
            law: AmplitudeLaw::of(&links.amplitude),
        }
    }

    /// A chunk's bind group: all sources' responses where they share one binding, else
    /// device `dev`'s and the jammers'.
    fn bind_group(
        &self,
        buffers: &PhaseBuffers,
        bytes: &ChunkBytes,
        dev: usize,
    ) -> wgpu::BindGroup {
        let (irs, jammers) = (self.irs, self.jammers);
        let iterate_bytes = 8 * self.m as u64;
        let (device_irs, jammer_irs) = if irs.shared() {
            let (buffer, _) = irs.locate(0);
            (buffer.as_entire_binding(), buffer.as_entire_binding())
        } else {
            let slice = |s: usize| {
                let (buffer, first) = irs.locate(s);
                bind_range(buffer, 8 * first as u64, iterate_bytes)
            };
            let (buffer, first) = irs.locate(self.first_jammer);
            let all_jammers = bind_range(
                buffer,
                8 * first as u64,
                8 * (irs.padded * (jammers - 1)) as u64 + iterate_bytes,
            );
            (slice(dev), all_jammers)
        };
        self.context
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("irs.phase_mm.bind_group"),
                layout: &self.context.phase_mm.layout,
                entries: &[
                    entry(
                        0,
                        bind(buffers.params.get(), size_of::<PhaseParams>() as u64),
                    ),
                    entry(1, bind(buffers.tasks.get(), bytes.tasks)),
                    entry(2, device_irs),
                    entry(3, jammer_irs),
                    entry(4, bind(buffers.states.get(), bytes.states)),
                    entry(5, bind(buffers.u_even.get(), bytes.iterates)),
                    entry(6, bind(buffers.u_odd.get(), bytes.iterates)),
                    entry(7, bind(buffers.phases.get(), bytes.phases)),
                    entry(8, bind(buffers.families.get(), bytes.families)),
                ],
            })
    }

    /// The encoders of a chunk of `count` tasks: its iterate dispatches, and its `finish`
    /// (empty for the resident kernel, whose last dispatch writes the phases). The streaming
    /// kernels' `start` is submitted here; the resident kernel's states are marked fresh.
    fn encode(
        &self,
        buffers: &PhaseBuffers,
        bind_group: &wgpu::BindGroup,
        count: usize,
    ) -> (wgpu::CommandEncoder, wgpu::CommandEncoder) {
        let (device, queue) = (&self.context.device, &self.context.queue);
        let encode = |pipeline: &wgpu::ComputePipeline, times: u32, grid: (u32, u32)| {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("irs.phase_mm.encoder"),
            });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("irs.phase_mm.pass"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(0, bind_group, &[]);
                pass.set_pipeline(pipeline);
                for _ in 0..times {
                    pass.dispatch_workgroups(grid.0, grid.1, 1);
                }
            }
            encoder
        };
        let count32 = count as u32;
        let kernels = &self.kernels;
        match &kernels.pipelines {
            Pipelines::Resident(pipeline) => {
                let fresh = SlotState {
                    done: SLOT_FRESH,
                    ..SlotState::default()
                };
                queue.write_buffer(
                    buffers.states.get(),
                    0,
                    bytemuck::cast_slice(&vec![fresh; count]),
                );
                // Nothing to finish: the last dispatch wrote the phases.
                let nothing = device.create_command_encoder(&Default::default());
                (encode(pipeline, kernels.dispatches, (count32, 1)), nothing)
            }
            Pipelines::Streaming([start, iterate, finish]) => {
                queue.submit([encode(start, 1, (count32, 1)).finish()]);
                let iterate = encode(iterate, kernels.dispatches, (count32, 1));
                let finish = encode(finish, 1, (kernels.finish_workgroups, count32));
                (iterate, finish)
            }
        }
    }
}

fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}
