//! The device–IRS and jammer–IRS responses of one scenario on the device, uploaded once and
//! kept while the [`Links`] content stays the same, in the two layouts the kernels read:
//! by source (phase_mm reads one device and the jammers, contiguously) and by element chunk
//! (channel_gain reads every source of an element together).

use num_complex::Complex64;
use rayon::prelude::*;

use super::context::Context;
use super::shaders::WORKGROUP_SIZE;
use crate::error::{Error, Result};
use crate::model::Links;
use crate::model::channel::Source;

/// Elements each invocation of `cascade_sums` adds up; a workgroup covers 4 096.
pub(super) const ELEMENTS_PER_THREAD: u32 = 16;
/// Sources per `cascade_sums` workgroup (`SOURCES_PER_GROUP` in `crates/kernels/shaders/channel_gain/gains.wgsl`).
pub(super) const SOURCES_PER_GROUP: usize = 8;

/// Source s of the kernels: the devices 0..K, then the jammers K..K + J.
pub(super) fn source(links: &Links, s: usize) -> Source {
    let k = links.devices.len();
    if s < k {
        Source::Device(s)
    } else {
        Source::Jammer(s - k)
    }
}

/// A range of IRS elements whose responses fit one binding.
pub(super) struct ElementChunk {
    pub offset: usize,
    pub len: usize,
    /// `cascade_sums` workgroups of this chunk, and how many precede it.
    pub workgroups: u32,
    pub workgroup_offset: u32,
    /// [group][element][4] vec4: sources 2p, 2p + 1 of each group of eight.
    pub buffer: wgpu::Buffer,
}

/// The responses by source, the jammers first so that they sit together at the start of
/// the first buffer: source s has place p (the jammers K + j at j, device k at J + k), at
/// element offset `padded · (p mod per_buffer)` of buffer `p / per_buffer`.
pub(super) struct SourceBuffers {
    pub buffers: Vec<wgpu::Buffer>,
    pub per_buffer: usize,
    /// M rounded up to a multiple of 64 elements (512 bytes).
    pub padded: usize,
    devices: usize,
    jammers: usize,
}

impl SourceBuffers {
    fn place(&self, s: usize) -> usize {
        if s >= self.devices {
            s - self.devices
        } else {
            s + self.jammers
        }
    }

    /// The buffer holding source s and the element where it starts.
    pub fn locate(&self, s: usize) -> (&wgpu::Buffer, usize) {
        let p = self.place(s);
        (
            &self.buffers[p / self.per_buffer],
            (p % self.per_buffer) * self.padded,
        )
    }

    /// Every source in one buffer: one dispatch serves tasks of any device.
    pub fn shared(&self) -> bool {
        self.buffers.len() == 1
    }
}

pub(super) struct Responses {
    key: u64,
    pub elements: usize,
    /// K + J.
    pub sources: usize,
    /// K, the devices (the sources before the jammers).
    pub devices: usize,
    /// RMS magnitude of each source's response: the uploaded a_s is h_sr / rms_s.
    pub rms: Vec<f64>,
    /// ‖a_s‖² (f64, from the f64 responses).
    pub norm: Vec<f64>,
    /// Σ_i conj(a_a[i]) a_b[i] for each pair of jammers, `[a][b]`.
    pub jammer_gram: Vec<Vec<Complex64>>,
    /// Σ_i conj(a_j[i]) a_k[i] for each jammer j and device k, `[j][k]`.
    pub cross: Vec<Vec<Complex64>>,
    by_source: Option<SourceBuffers>,
    by_element: Option<Vec<ElementChunk>>,
}

/// A 64-bit digest of everything uploaded (array shape and every response value).
fn key_of(links: &Links) -> u64 {
    let mix = |h: u64, w: u64| (h.rotate_left(5) ^ w).wrapping_mul(0x517c_c1b7_2722_0a95);
    let per_source: Vec<u64> = (0..links.devices.len() + links.jammer_count())
        .into_par_iter()
        .map(|s| {
            links
                .source_irs(source(links, s))
                .iter()
                .fold(s as u64, |h, z| mix(mix(h, z.re.to_bits()), z.im.to_bits()))
        })
        .collect();
    let shape = [
        links.irs.elements_x as u64,
        links.irs.elements_z as u64,
        links.devices.len() as u64,
        links.jammer_count() as u64,
    ];
    shape.iter().chain(&per_source).fold(0, |h, &w| mix(h, w))
}

impl Responses {
    /// The responses of `links`, reusing `cached` when its content is the same.
    pub fn of<'a>(cached: &'a mut Option<Responses>, links: &Links) -> Result<&'a mut Responses> {
        let key = key_of(links);
        if cached.as_ref().is_none_or(|r| r.key != key) {
            *cached = Some(Responses::new(links, key)?);
        }
        Ok(cached.as_mut().expect("set above"))
    }

    fn new(links: &Links, key: u64) -> Result<Responses> {
        let elements = links.elements();
        let devices = links.devices.len();
        let sources = devices + links.jammer_count();
        for s in 0..sources {
            let len = links.source_irs(source(links, s)).len();
            if len != elements {
                return Err(Error::invalid(
                    format!("links response of source {s}"),
                    format!("{len} entries"),
                    format!("M = {elements} entries (M_x · M_z)"),
                ));
            }
        }
        let rms: Vec<f64> = (0..sources)
            .map(|s| {
                let h = links.source_irs(source(links, s));
                let mean = h.iter().map(|z| z.norm_sqr()).sum::<f64>() / elements.max(1) as f64;
                if mean > 0.0 { mean.sqrt() } else { 1.0 }
            })
            .collect();
        let scaled = |s: usize| {
            let r = rms[s];
            links
                .source_irs(source(links, s))
                .iter()
                .map(move |z| z / r)
        };
        let norm = (0..sources)
            .map(|s| scaled(s).map(|a| a.norm_sqr()).sum())
            .collect();
        let pair = |a: usize, b: usize| -> Complex64 {
            scaled(a).zip(scaled(b)).map(|(x, y)| x.conj() * y).sum()
        };
        let jammer_gram = (devices..sources)
            .map(|a| (devices..sources).map(|b| pair(a, b)).collect())
            .collect();
        let cross = (devices..sources)
            .map(|j| (0..devices).map(|k| pair(j, k)).collect())
            .collect();
        Ok(Responses {
            key,
            elements,
            sources,
            devices,
            rms,
            norm,
            jammer_gram,
            cross,
            by_source: None,
            by_element: None,
        })
    }

    /// a_s as M complex f32 per source, source after source (each padded to a 512-byte
    /// multiple so that a slice of one source is a valid binding offset), as many sources
    /// per buffer as one binding holds (phase_mm).
    pub fn by_source(&mut self, context: &Context, links: &Links) -> Result<&SourceBuffers> {
        if self.by_source.is_none() {
            let padded = self.elements.max(1).next_multiple_of(64);
            let source_bytes = 8 * padded as u64;
            if source_bytes > context.limits.binding_bytes {
                return Err(too_large(
                    "phase_mm: one source's IRS response",
                    source_bytes,
                    context.limits.binding_bytes,
                ));
            }
            let per_buffer =
                ((context.limits.binding_bytes / source_bytes) as usize).clamp(1, self.sources);
            let jammers = self.sources - self.devices;
            if per_buffer < jammers {
                return Err(too_large(
                    "phase_mm: the IRS responses of all jammers in one binding",
                    source_bytes * jammers as u64,
                    context.limits.binding_bytes,
                ));
            }
            // Place p holds the jammers first, then the devices (`SourceBuffers::place`).
            let source_at = |p: usize| {
                if p < jammers {
                    self.devices + p
                } else {
                    p - jammers
                }
            };
            let buffers = (0..self.sources)
                .step_by(per_buffer)
                .map(|first| {
                    let count = per_buffer.min(self.sources - first);
                    let mut data = vec![[0f32; 2]; count * padded];
                    for (p, out) in (first..first + count).zip(data.chunks_mut(padded)) {
                        let s = source_at(p);
                        let r = self.rms[s];
                        for (o, z) in out.iter_mut().zip(links.source_irs(source(links, s))) {
                            *o = [(z.re / r) as f32, (z.im / r) as f32];
                        }
                    }
                    let buffer = context.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("irs.phase_mm.source_irs"),
                        size: 8 * data.len() as u64,
                        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    });
                    context
                        .queue
                        .write_buffer(&buffer, 0, bytemuck::cast_slice(&data));
                    buffer
                })
                .collect();
            self.by_source = Some(SourceBuffers {
                buffers,
                per_buffer,
                padded,
                devices: self.devices,
                jammers,
            });
        }
        Ok(self.by_source.as_ref().expect("set above"))
    }

    /// a_s of every source by element chunk (channel_gain), each chunk within one binding.
    pub fn by_element(&mut self, context: &Context, links: &Links) -> Result<&[ElementChunk]> {
        if self.by_element.is_none() {
            let groups = self.sources.div_ceil(SOURCES_PER_GROUP);
            let per_workgroup = (WORKGROUP_SIZE * ELEMENTS_PER_THREAD) as usize;
            let bytes_per_element = (groups * SOURCES_PER_GROUP * 8) as u64;
            let fit = (context.limits.binding_bytes / bytes_per_element) as usize;
            let max_len = if self.elements <= fit {
                self.elements
            } else {
                (fit / per_workgroup) * per_workgroup
            };
            let max_len =
                max_len.min(context.limits.workgroups_per_dimension as usize * per_workgroup);
            if max_len == 0 {
                return Err(too_large(
                    "channel_gain: the IRS responses of one workgroup's elements",
                    bytes_per_element * per_workgroup as u64,
                    context.limits.binding_bytes,
                ));
            }
            let scaled: Vec<Vec<Complex64>> = (0..self.sources)
                .map(|s| {
                    let r = self.rms[s];
                    links
                        .source_irs(source(links, s))
                        .iter()
                        .map(|z| z / r)
                        .collect()
                })
                .collect();
            let mut chunks = Vec::new();
            let mut offset = 0;
            let mut workgroup_offset = 0;
            while offset < self.elements {
                let len = max_len.min(self.elements - offset);
                let mut data = vec![[0f32; 4]; groups * len * 4];
                for (s, a) in scaled.iter().enumerate() {
                    let (g, lane) = (s / SOURCES_PER_GROUP, s % SOURCES_PER_GROUP);
                    let (pair, half) = (lane / 2, 2 * (lane % 2));
                    for i in 0..len {
                        let z = a[offset + i];
                        let slot = &mut data[(g * len + i) * 4 + pair];
                        slot[half] = z.re as f32;
                        slot[half + 1] = z.im as f32;
                    }
                }
                let buffer = context.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("irs.channel_gain.source_irs"),
                    size: (16 * data.len() as u64).next_multiple_of(256),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                context
                    .queue
                    .write_buffer(&buffer, 0, bytemuck::cast_slice(&data));
                let workgroups = len.div_ceil(per_workgroup) as u32;
                chunks.push(ElementChunk {
                    offset,
                    len,
                    workgroups,
                    workgroup_offset,
                    buffer,
                });
                offset += len;
                workgroup_offset += workgroups;
            }
            self.by_element = Some(chunks);
        }
        Ok(self.by_element.as_deref().expect("set above"))
    }
}

pub(super) fn too_large(resource: &str, required: u64, limit: u64) -> Error {
    Error::DeviceLimit {
        resource: resource.to_string(),
        required,
        limit,
        hint: "use --backend cpu for this configuration, or a device with larger \
               storage bindings"
            .to_string(),
    }
}
