//! Device buffers kept across calls, the bindings made of them, and the views of mapped bytes.

/// A buffer kept across calls, reallocated only when a call needs more.
pub(super) struct Reusable {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
}

impl Reusable {
    pub(super) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Reusable {
        Reusable {
            label,
            usage,
            buffer: None,
        }
    }

    /// A buffer of at least `bytes` (rounded up to 256, grown by at least doubling up to
    /// `cap`).
    pub(super) fn ensure(&mut self, device: &wgpu::Device, bytes: u64, cap: u64) -> &wgpu::Buffer {
        let bytes = bytes.max(4).next_multiple_of(256);
        let current = self.buffer.as_ref().map_or(0, |b| b.size());
        if current < bytes {
            let size = (current * 2).clamp(bytes, cap.max(bytes));
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buffer.as_ref().expect("allocated above")
    }

    pub(super) fn get(&self) -> &wgpu::Buffer {
        self.buffer
            .as_ref()
            .expect("ensure() is called before the buffer is bound")
    }
}

/// `bytes` of `buffer` from its start, as a binding.
pub(super) fn bind(buffer: &wgpu::Buffer, bytes: u64) -> wgpu::BindingResource<'_> {
    bind_range(buffer, 0, bytes)
}

/// `bytes` of `buffer` from `offset` (a multiple of 256), as a binding.
pub(super) fn bind_range(
    buffer: &wgpu::Buffer,
    offset: u64,
    bytes: u64,
) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset,
        size: wgpu::BufferSize::new(bytes.max(4).next_multiple_of(4)),
    })
}

/// Splits `workgroups` into a grid (x, y) with x, y ≤ `max`; shaders index y · x_extent + x.
pub(super) fn grid(workgroups: u32, max: u32) -> (u32, u32) {
    let x = workgroups.clamp(1, max);
    (x, workgroups.div_ceil(x).max(1))
}

/// u32 words of mapped bytes (copied only if the mapping is not 4-byte aligned).
pub(super) fn words<T: bytemuck::Pod>(bytes: &[u8]) -> std::borrow::Cow<'_, [T]> {
    match bytemuck::try_cast_slice(bytes) {
        Ok(words) => std::borrow::Cow::Borrowed(words),
        Err(_) => std::borrow::Cow::Owned(bytemuck::pod_collect_to_vec(bytes)),
    }
}

/// The channel gains' buffers (`crates/kernels/shaders/channel_gain/`).
pub(super) struct GainBuffers {
    pub(super) params: Reusable,
    pub(super) slots: Reusable,
    pub(super) theta: Reusable,
    pub(super) partials: Reusable,
    pub(super) links: Reusable,
    pub(super) gains: Reusable,
    /// Host copy of one chunk of phases in fixed-point turns.
    pub(super) theta_turns: Vec<u32>,
}

impl GainBuffers {
    pub(super) fn new() -> GainBuffers {
        use wgpu::BufferUsages as U;
        GainBuffers {
            params: Reusable::new("irs.channel_gain.params", U::STORAGE | U::COPY_DST),
            slots: Reusable::new("irs.channel_gain.slots", U::STORAGE | U::COPY_DST),
            theta: Reusable::new("irs.channel_gain.theta", U::STORAGE | U::COPY_DST),
            partials: Reusable::new("irs.channel_gain.partials", U::STORAGE),
            links: Reusable::new("irs.channel_gain.links", U::STORAGE | U::COPY_DST),
            gains: Reusable::new("irs.channel_gain.gains", U::STORAGE | U::COPY_SRC),
            theta_turns: Vec::new(),
        }
    }
}

/// The phase update's buffers (`crates/kernels/shaders/phase_mm/`, `crates/kernels/shaders/phase_family/`).
pub(super) struct PhaseBuffers {
    pub(super) params: Reusable,
    pub(super) tasks: Reusable,
    pub(super) states: Reusable,
    pub(super) families: Reusable,
    pub(super) u_even: Reusable,
    pub(super) u_odd: Reusable,
    pub(super) phases: Reusable,
    /// Host copy of one chunk's start phases in fixed-point turns.
    pub(super) phase_turns: Vec<u32>,
}

impl PhaseBuffers {
    pub(super) fn new() -> PhaseBuffers {
        use wgpu::BufferUsages as U;
        PhaseBuffers {
            params: Reusable::new("irs.phase_mm.params", U::STORAGE | U::COPY_DST),
            tasks: Reusable::new("irs.phase_mm.tasks", U::STORAGE | U::COPY_DST),
            states: Reusable::new(
                "irs.phase_mm.states",
                U::STORAGE | U::COPY_SRC | U::COPY_DST,
            ),
            families: Reusable::new("irs.phase_mm.families", U::STORAGE | U::COPY_DST),
            u_even: Reusable::new("irs.phase_mm.u_even", U::STORAGE),
            u_odd: Reusable::new("irs.phase_mm.u_odd", U::STORAGE),
            phases: Reusable::new(
                "irs.phase_mm.phases",
                U::STORAGE | U::COPY_DST | U::COPY_SRC,
            ),
            phase_turns: Vec::new(),
        }
    }
}
