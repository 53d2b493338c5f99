//! Host side of `crates/kernels/shaders/channel_gain/` (CPU twin: `backend/cpu/channel_gain.rs`).
//!
//! Per slot the host forms, in f64, the steering phase of a(q[n]) in fixed-point turns, and
//! per slot and source the direct link h_xu and the cascade amplitude, scaled so that the
//! largest possible channel is 1 (f32 range); the phases go up
//! as fixed-point turns. Slots are chunked so that the phases, partial sums and links each
//! fit one binding; elements are chunked as the responses are ([`ElementChunk`]).

use std::sync::Mutex;

use rayon::prelude::*;

use super::buffers::{GainBuffers, bind, grid, words};
use super::context::Context;
use super::layout::{
    AmplitudeLaw, GainParams, GainSlot, NearField, SourceLink, Steering, radians_to_turns,
};
use super::responses::{ELEMENTS_PER_THREAD, ElementChunk, Responses, SOURCES_PER_GROUP, source};
use super::workspace::Workspace;
use crate::error::{Error, Result};
use crate::model::{Gains, Links};
use crate::scenario::IrsChannel;
use num_complex::Complex64;

/// Invocations per workgroup of the `finish_gains` entry point.
const GAINS_WORKGROUP_SIZE: u32 = 64;

/// No IRS: only the direct links, in f64 on the host (as the CPU backend).
fn direct_only(links: &Links, positions: &[[f64; 3]]) -> Gains {
    let k = links.devices.len();
    let gain = |s: usize, q: &[f64; 3]| links.direct(source(links, s), q).norm_sqr();
    let of = |s: usize| positions.iter().map(|q| gain(s, q)).collect();
    Gains {
        device: (0..k).map(of).collect(),
        jammer: (k..k + links.jammer_count()).map(of).collect(),
    }
}

/// What `finish` forms from a slot's partial sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Finish {
    /// g = |h|² per slot and source (`finish_gains`).
    Gains,
    /// h itself, two f32 per slot and source (`finish_channels`).
    Channels,
}

impl Finish {
    fn entry(self) -> &'static str {
        match self {
            Finish::Gains => "finish_gains",
            Finish::Channels => "finish_channels",
        }
    }

    /// f32 words per slot and source.
    fn width(self) -> usize {
        match self {
            Finish::Gains => 1,
            Finish::Channels => 2,
        }
    }
}

fn check_slots(positions: &[[f64; 3]], per_slot: usize, what: &str) -> Result<()> {
    if positions.len() != per_slot {
        return Err(Error::invalid(
            what,
            format!("{per_slot} vectors"),
            format!("one per slot ({} slots)", positions.len()),
        ));
    }
    Ok(())
}

pub(super) fn run(
    context: &Context,
    workspace: &Mutex<Workspace>,
    links: &Links,
    positions: &[[f64; 3]],
    phases: &[Vec<f64>],
) -> Result<Gains> {
    check_slots(positions, phases.len(), "phases")?;
    let n = positions.len();
    let sources = links.devices.len() + links.jammer_count();
    if links.elements() == 0 || n == 0 {
        return Ok(direct_only(links, positions));
    }
    let mut gains = vec![vec![0.0; n]; sources];
    sweep(
        context,
        workspace,
        links,
        positions,
        phases,
        Finish::Gains,
        |first, scaled, scales| {
            for (i, (g, scale)) in scaled.iter().zip(scales).enumerate() {
                let (slot, s) = (i / sources, i % sources);
                gains[s][first + slot] = *g as f64 / (scale * scale);
            }
        },
    )?;
    let jammer = gains.split_off(links.devices.len());
    Ok(Gains {
        device: gains,
        jammer,
    })
}

/// The channel h of every source (devices, then jammers) in every slot, `[slot][source]`:
/// the complex numbers whose |·|² [`run`] returns. f32 on the device, each slot and source
/// scaled as there.
pub(super) fn channels(
    context: &Context,
    workspace: &Mutex<Workspace>,
    links: &Links,
    positions: &[[f64; 3]],
    phases: &[Vec<f64>],
) -> Result<Vec<Vec<Complex64>>> {
    check_slots(positions, phases.len(), "phases")?;
    let sources = links.devices.len() + links.jammer_count();
    let direct = |q: &[f64; 3]| -> Vec<Complex64> {
        (0..sources)
            .map(|s| links.direct(source(links, s), q))
            .collect()
    };
    if links.elements() == 0 || positions.is_empty() {
        return Ok(positions.iter().map(direct).collect());
    }
    let mut out = vec![vec![Complex64::new(0.0, 0.0); sources]; positions.len()];
    sweep(
        context,
        workspace,
        links,
        positions,
        phases,
        Finish::Channels,
        |first, scaled, scales| {
            for (i, scale) in scales.iter().enumerate() {
                let h = Complex64::new(scaled[2 * i] as f64, scaled[2 * i + 1] as f64);
                out[first + i / sources][i % sources] = h / *scale;
            }
        },
    )?;
    Ok(out)
}

/// `cascade_sums` and `finish` over every chunk of slots; `consume(first slot, words,
/// scales)` takes each chunk's results (`finish.width()` f32 per slot and source) with the
/// scale of each slot and source.
#[allow(clippy::too_many_arguments)]
fn sweep(
    context: &Context,
    workspace: &Mutex<Workspace>,
    links: &Links,
    positions: &[[f64; 3]],
    phases: &[Vec<f64>],
    finish: Finish,
    mut consume: impl FnMut(usize, &[f32], &[f64]),
) -> Result<()> {
    let n = positions.len();
    let sources = links.devices.len() + links.jammer_count();
    let mut workspace = workspace.lock().unwrap_or_else(|p| p.into_inner());
    let workspace = &mut *workspace;
    let responses = Responses::of(&mut workspace.responses, links)?;
    let rms = responses.rms.clone();
    let chunks = responses.by_element(context, links)?;
    let sizes = Sizes::of(context, chunks, sources, n, finish.width())?;
    for first in (0..n).step_by(sizes.slots_per_chunk) {
        let count = sizes.slots_per_chunk.min(n - first);
        let slot_range = first..first + count;
        let (slots, source_links, scales) = slot_twins(
            links,
            &rms,
            &positions[slot_range.clone()],
            &phases[slot_range.clone()],
        );
        let bytes = upload_slots(context, &mut workspace.gain, &sizes, &slots, &source_links);
        for (c, chunk) in chunks.iter().enumerate() {
            let theta_bytes = upload_theta(
                context,
                &mut workspace.gain,
                chunk,
                &phases[slot_range.clone()],
            );
            let params = gain_params(links, &sizes, chunk, count);
            let buffers = &workspace.gain;
            let queue = &context.queue;
            queue.write_buffer(buffers.params.get(), 0, bytemuck::bytes_of(&params));
            let bind_group = bind_group(context, buffers, &bytes, theta_bytes, chunk);
            let last = c + 1 == chunks.len();
            let finish = last.then_some(finish);
            let encoder = encode(context, &bind_group, chunk, &sizes, count, finish);
            if !last {
                queue.submit([encoder.finish()]);
                continue;
            }
            context.read_back(
                &mut workspace.staging,
                encoder,
                &[(buffers.gains.get(), bytes.gains)],
                |parts| consume(first, &words::<f32>(parts[0]), &scales),
            )?;
        }
        context.failure("channel_gain")?;
    }
    Ok(())
}

/// The params of one element chunk of a chunk of `count` slots.
fn gain_params(links: &Links, sizes: &Sizes, chunk: &ElementChunk, count: usize) -> GainParams {
    GainParams {
        slots: count as u32,
        sources: sizes.sources as u32,
        groups: sizes.groups as u32,
        elements_z: links.irs.elements_z as u32,
        element_offset: chunk.offset as u32,
        chunk_elements: chunk.len as u32,
        elements_per_thread: ELEMENTS_PER_THREAD,
        total_workgroups: sizes.total_workgroups,
        workgroup_offset: chunk.workgroup_offset,
        near_field: (links.irs.channel == IrsChannel::NearField) as u32,
        spacing_wavelengths: (links.irs.spacing_m / links.irs.wavelength_m) as f32,
        law: AmplitudeLaw::of(&links.amplitude),
        ..GainParams::default()
    }
}

/// The robust phase step's weighted cascades: ω[n][i] = Σ_x w[n][x] b_x[i] with b_x[i] =
/// conj(h_xr[i]) h_ru[i] the cascade of source x (devices, then jammers) with the UAV at
/// `positions[n]`, `[slot][element]`. The reflection law plays no part (no phases). f32 on
/// the device: per slot the weights times the cascade amplitudes go up divided by their
/// largest, which comes back on the host.
pub(super) fn weighted_cascades(
    context: &Context,
    workspace: &Mutex<Workspace>,
    links: &Links,
    positions: &[[f64; 3]],
    weights: &[Vec<Complex64>],
) -> Result<Vec<Vec<Complex64>>> {
    check_slots(positions, weights.len(), "weights")?;
    let n = positions.len();
    let m = links.elements();
    let sources = links.devices.len() + links.jammer_count();
    if m == 0 || n == 0 {
        return Ok(vec![Vec::new(); n]);
    }
    let mut workspace = workspace.lock().unwrap_or_else(|p| p.into_inner());
    let workspace = &mut *workspace;
    let responses = Responses::of(&mut workspace.responses, links)?;
    let rms = responses.rms.clone();
    let chunks = responses.by_element(context, links)?;
    let sizes = Sizes::of(context, chunks, sources, n, 1)?;
    let longest = chunks.iter().map(|c| c.len).max().unwrap_or(1);
    let slots_per_chunk = sizes
        .slots_per_chunk
        .min((context.limits.binding_bytes / (8 * longest as u64)).max(1) as usize);
    let mut out = vec![vec![Complex64::new(0.0, 0.0); m]; n];
    for first in (0..n).step_by(slots_per_chunk) {
        let count = slots_per_chunk.min(n - first);
        let (slots, source_links, scales) = weight_twins(
            links,
            &rms,
            &positions[first..first + count],
            &weights[first..first + count],
        );
        let bytes = upload_slots(context, &mut workspace.gain, &sizes, &slots, &source_links);
        for chunk in chunks {
            let params = gain_params(links, &sizes, chunk, count);
            let buffers = &mut workspace.gain;
            let omega_bytes = (count * chunk.len * 8) as u64;
            let limit = context.limits.binding_bytes;
            buffers.gains.ensure(&context.device, omega_bytes, limit);
            buffers.theta.ensure(&context.device, 4, limit);
            let buffers = &workspace.gain;
            context
                .queue
                .write_buffer(buffers.params.get(), 0, bytemuck::bytes_of(&params));
            let bytes = ChunkBytes {
                gains: omega_bytes,
                ..bytes
            };
            let bind_group = bind_group(context, buffers, &bytes, 4, chunk);
            let mut encoder =
                context
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("irs.weighted_cascades.encoder"),
                    });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("irs.weighted_cascades.pass"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(0, &bind_group, &[]);
                pass.set_pipeline(
                    context
                        .channel_gain
                        .pipeline("weighted_cascades")
                        .expect("compiled at context creation"),
                );
                let groups = (chunk.len as u32).div_ceil(super::shaders::WORKGROUP_SIZE);
                pass.dispatch_workgroups(groups, count as u32, 1);
            }
            context.read_back(
                &mut workspace.staging,
                encoder,
                &[(workspace.gain.gains.get(), omega_bytes)],
                |parts| {
                    let omega = words::<f32>(parts[0]);
                    for slot in 0..count {
                        let row = &mut out[first + slot][chunk.offset..chunk.offset + chunk.len];
                        for (i, o) in row.iter_mut().enumerate() {
                            let at = 2 * (slot * chunk.len + i);
                            *o = Complex64::new(omega[at] as f64, omega[at + 1] as f64)
                                * scales[slot];
                        }
                    }
                },
            )?;
        }
        context.failure("weighted_cascades")?;
    }
    Ok(out)
}

/// [`slot_twins`] for `weighted_cascades`: per slot the geometry, and per slot and source the
/// weight times the cascade amplitude α_x = rms|h_xr| · √ρ / D_ru in `direct` (so that
/// w_x b_x[i] = w_x α_x conj(a_x[i]) a_u[i]), divided by the slot's largest, which is
/// returned per slot.
fn weight_twins(
    links: &Links,
    rms: &[f64],
    positions: &[[f64; 3]],
    weights: &[Vec<Complex64>],
) -> (Vec<GainSlot>, Vec<SourceLink>, Vec<f64>) {
    let mut slots = Vec::with_capacity(positions.len());
    let mut scales = Vec::with_capacity(positions.len());
    let mut source_links = Vec::with_capacity(positions.len() * rms.len());
    for (q, w) in positions.iter().zip(weights) {
        let (steering, dist) = Steering::toward(&links.irs, q);
        slots.push(GainSlot {
            steering,
            near: NearField::toward(&links.irs, q),
            phased_elements: links.elements() as u32,
        });
        let irs_uav = links.ref_gain.sqrt() / dist;
        let scaled: Vec<Complex64> = rms
            .iter()
            .enumerate()
            .map(|(s, &r)| w.get(s).copied().unwrap_or_default() * (r * irs_uav))
            .collect();
        let largest = scaled.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let scale = if largest > 0.0 { largest } else { 1.0 };
        scales.push(scale);
        source_links.extend(scaled.iter().map(|z| SourceLink {
            direct: [(z.re / scale) as f32, (z.im / scale) as f32],
            alpha: 0.0,
            _pad: 0,
        }));
    }
    (slots, source_links, scales)
}

/// The grid of one call: source groups, partial sums per slot, and the slots per chunk
/// (so that the phases, partial sums and links of a chunk each fit one binding).
struct Sizes {
    sources: usize,
    /// f32 words per slot and source of the results ([`Finish::width`]).
    width: usize,
    groups: usize,
    /// Partial sums per element workgroup and slot: the sources padded to whole groups.
    stride: u64,
    total_workgroups: u32,
    slots_per_chunk: usize,
}

impl Sizes {
    fn of(
        context: &Context,
        chunks: &[ElementChunk],
        sources: usize,
        n: usize,
        width: usize,
    ) -> Result<Sizes> {
        let limit = context.limits.binding_bytes;
        let groups = sources.div_ceil(SOURCES_PER_GROUP);
        let stride = (groups * SOURCES_PER_GROUP) as u64;
        let total_workgroups: u32 = chunks.iter().map(|c| c.workgroups).sum();
        let longest = chunks.iter().map(|c| c.len).max().unwrap_or(1) as u64;
        let per_slot = [
            4 * longest,                          // theta
            8 * stride * total_workgroups as u64, // partials
            16 * sources as u64,                  // links
            4 * (width * sources) as u64,         // gains or channels
        ];
        let slots_per_chunk = per_slot
            .iter()
            .map(|&bytes| limit / bytes)
            .min()
            .unwrap_or(0)
            .min(context.limits.workgroups_per_dimension as u64)
            .min(n as u64) as usize;
        if slots_per_chunk == 0 {
            let worst = per_slot.iter().copied().max().unwrap_or(0);
            return Err(super::responses::too_large(
                "channel_gain: one slot's phases or partial sums",
                worst,
                limit,
            ));
        }
        Ok(Sizes {
            sources,
            width,
            groups,
            stride,
            total_workgroups,
            slots_per_chunk,
        })
    }
}

/// The shader's view of a chunk of slots, formed in f64: per slot its geometry, per slot and
/// source the direct link and cascade amplitude, and the scale of each.
///
/// Per slot and source, the amplitudes are sent scaled so that the largest possible
/// channel |h| + α r M is 1 (α: the cascade's amplitude per element, responses at RMS 1;
/// r bounds the near field's per-element D / d_i, 1 in the far field):
/// f32 then never overflows, whatever ρ and the distances, and a gain comes back as
/// g_scaled / scale² in f64. σ plays no part (g/σ² alone reaches 1e80 in range).
fn slot_twins(
    links: &Links,
    rms: &[f64],
    positions: &[[f64; 3]],
    phases: &[Vec<f64>],
) -> (Vec<GainSlot>, Vec<SourceLink>, Vec<f64>) {
    let m = links.elements();
    let sources = rms.len();
    let mut slots = Vec::with_capacity(positions.len());
    let mut scales = Vec::with_capacity(positions.len() * sources);
    let mut source_links = Vec::with_capacity(positions.len() * sources);
    for (q, theta) in positions.iter().zip(phases) {
        let (steering, dist) = Steering::toward(&links.irs, q);
        slots.push(GainSlot {
            steering,
            near: NearField::toward(&links.irs, q),
            phased_elements: theta.len().min(m) as u32,
        });
        // The shader's per-element amplitudes D / d_i reach at most this.
        let irs_uav = links.ref_gain.sqrt() / dist;
        let bound = links.irs.amplitude_bound(q);
        for (s, &rms_s) in rms.iter().enumerate() {
            let direct = links.direct(source(links, s), q);
            let alpha = rms_s * irs_uav;
            let largest = direct.norm() + alpha * bound * m as f64;
            let scale = if largest > 0.0 { 1.0 / largest } else { 1.0 };
            let direct = direct * scale;
            scales.push(scale);
            source_links.push(SourceLink {
                direct: [direct.re as f32, direct.im as f32],
                alpha: (alpha * scale) as f32,
                _pad: 0,
            });
        }
    }
    (slots, source_links, scales)
}

/// The bytes of a chunk of slots' bindings, other than the phases.
struct ChunkBytes {
    slots: u64,
    links: u64,
    partials: u64,
    gains: u64,
}

/// Uploads a chunk of slots' geometry and links, and sizes its partial sums and gains.
fn upload_slots(
    context: &Context,
    buffers: &mut GainBuffers,
    sizes: &Sizes,
    slots: &[GainSlot],
    source_links: &[SourceLink],
) -> ChunkBytes {
    let (device, queue) = (&context.device, &context.queue);
    let limit = context.limits.binding_bytes;
    let count = slots.len() as u64;
    let bytes = ChunkBytes {
        slots: count * size_of::<GainSlot>() as u64,
        links: size_of_val(source_links) as u64,
        partials: count * sizes.total_workgroups as u64 * sizes.stride * 8,
        gains: count * (sizes.width * sizes.sources) as u64 * 4,
    };
    queue.write_buffer(
        buffers.slots.ensure(device, bytes.slots, limit),
        0,
        bytemuck::cast_slice(slots),
    );
    queue.write_buffer(
        buffers.links.ensure(device, bytes.links, limit),
        0,
        bytemuck::cast_slice(source_links),
    );
    buffers.partials.ensure(device, bytes.partials, limit);
    buffers.gains.ensure(device, bytes.gains, limit);
    buffers
        .params
        .ensure(device, size_of::<GainParams>() as u64, u64::MAX);
    bytes
}

/// Uploads the phases of element chunk `chunk` for a chunk of slots, in fixed-point turns;
/// returns their bytes.
fn upload_theta(
    context: &Context,
    buffers: &mut GainBuffers,
    chunk: &ElementChunk,
    phases: &[Vec<f64>],
) -> u64 {
    let theta_bytes = (phases.len() * chunk.len * 4) as u64;
    buffers.theta_turns.resize(phases.len() * chunk.len, 0);
    buffers
        .theta_turns
        .par_chunks_mut(chunk.len)
        .zip(phases)
        .for_each(|(out, theta)| {
            let theta = theta.get(chunk.offset..).unwrap_or(&[]);
            let have = theta.len().min(chunk.len);
            for (o, &t) in out.iter_mut().zip(&theta[..have]) {
                *o = radians_to_turns(t);
            }
            out[have..].fill(0); // elements without a phase are skipped in the shader
        });
    context.queue.write_buffer(
        buffers
            .theta
            .ensure(&context.device, theta_bytes, context.limits.binding_bytes),
        0,
        bytemuck::cast_slice(&buffers.theta_turns),
    );
    theta_bytes
}

fn bind_group(
    context: &Context,
    buffers: &GainBuffers,
    bytes: &ChunkBytes,
    theta_bytes: u64,
    chunk: &ElementChunk,
) -> wgpu::BindGroup {
    context
        .device
        .create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("irs.channel_gain.bind_group"),
            layout: &context.channel_gain.layout,
            entries: &[
                entry(
                    0,
                    bind(buffers.params.get(), size_of::<GainParams>() as u64),
                ),
                entry(1, bind(buffers.slots.get(), bytes.slots)),
                entry(2, bind(buffers.theta.get(), theta_bytes)),
                entry(3, chunk.buffer.as_entire_binding()),
                entry(4, bind(buffers.partials.get(), bytes.partials)),
                entry(5, bind(buffers.links.get(), bytes.links)),
                entry(6, bind(buffers.gains.get(), bytes.gains)),
            ],
        })
}

/// `cascade_sums` over one element chunk for `count` slots, and after the last chunk
/// (`finish` given) its finishing entry point.
fn encode(
    context: &Context,
    bind_group: &wgpu::BindGroup,
    chunk: &ElementChunk,
    sizes: &Sizes,
    count: usize,
    finish: Option<Finish>,
) -> wgpu::CommandEncoder {
    let mut encoder = context
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("irs.channel_gain.encoder"),
        });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("irs.channel_gain.pass"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, bind_group, &[]);
        pass.set_pipeline(
            context
                .channel_gain
                .pipeline("cascade_sums")
                .expect("compiled at context creation"),
        );
        pass.dispatch_workgroups(chunk.workgroups, count as u32, sizes.groups as u32);
        if let Some(finish) = finish {
            let invocations = (count * sizes.sources) as u32;
            let (x, y) = grid(
                invocations.div_ceil(GAINS_WORKGROUP_SIZE),
                context.limits.workgroups_per_dimension,
            );
            pass.set_pipeline(
                context
                    .channel_gain
                    .pipeline(finish.entry())
                    .expect("compiled at context creation"),
            );
            pass.dispatch_workgroups(x, y, 1);
        }
    }
    encoder
}

fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::gpu::shaders::WORKGROUP_SIZE;

    #[test]
    fn chunk_arithmetic_reaches_every_element_once() {
        // The grid of `cascade_sums` covers each element of a chunk exactly once.
        let per_workgroup = (WORKGROUP_SIZE * ELEMENTS_PER_THREAD) as usize;
        for len in [1usize, 150, 4095, 4096, 4097, 1 << 20] {
            let workgroups = len.div_ceil(per_workgroup);
            let mut covered = 0;
            for w in 0..workgroups {
                for t in 0..ELEMENTS_PER_THREAD as usize {
                    for lid in 0..WORKGROUP_SIZE as usize {
                        let local = w * per_workgroup + t * WORKGROUP_SIZE as usize + lid;
                        if local < len {
                            covered += 1;
                        }
                    }
                }
            }
            assert_eq!(covered, len);
        }
    }
}
