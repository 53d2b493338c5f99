//! The buffers the kernels reuse across calls, and the responses of the current scenario.

use super::buffers::{GainBuffers, PhaseBuffers, Reusable};
use super::responses::Responses;

/// Buffers reused across calls, and the responses of the current scenario.
pub(super) struct Workspace {
    pub(super) responses: Option<Responses>,
    pub(super) gain: GainBuffers,
    pub(super) phase: PhaseBuffers,
    pub(super) staging: Reusable,
}

impl Workspace {
    pub(super) fn new() -> Workspace {
        Workspace {
            responses: None,
            gain: GainBuffers::new(),
            phase: PhaseBuffers::new(),
            staging: Reusable::new(
                "irs.readback.staging",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
        }
    }
}
