//! The compute pipelines: one bind group layout per stage, a pipeline per entry point, and
//! the shader modules they are built from (bounds-checked, without naga's forced loop bound).

/// The bindings of the channel gains' module in binding order, all storage buffers.
pub(super) const CHANNEL_GAIN_BINDINGS: [Binding; 7] = {
    use Binding::{Read, ReadWrite};
    [Read, Read, Read, Read, ReadWrite, Read, ReadWrite]
};
/// The bindings of the phase modules in binding order, all storage buffers (`params`
/// included: see its comment in `crates/kernels/shaders/phase_mm/slot.wgsl`); the streaming and resident
/// modules leave the last (the family search's `families`) unused.
pub(super) const PHASE_MM_BINDINGS: [Binding; 9] = {
    use Binding::{Read, ReadWrite};
    [
        Read, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
    ]
};
/// Storage buffers per shader stage the kernels need.
pub(super) const STORAGE_BUFFERS: u32 = if PHASE_MM_BINDINGS.len() > CHANNEL_GAIN_BINDINGS.len() {
    PHASE_MM_BINDINGS.len() as u32
} else {
    CHANNEL_GAIN_BINDINGS.len() as u32
};

/// A compute pipeline per entry point, all sharing one bind group layout per shader.
#[derive(Clone)]
pub(super) struct Stage {
    pub(super) layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: Vec<(&'static str, wgpu::ComputePipeline)>,
}

/// A shader module with bounds checks on and naga's forced loop bounds off.
pub(super) fn shader_module(
    device: &wgpu::Device,
    label: &str,
    source: &str,
) -> wgpu::ShaderModule {
    let descriptor = wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    };
    // Bounds checks stay on. The forced loop bound (a counter naga adds to every loop
    // against drivers that assume forward progress) halves lavapipe's throughput.
    // SAFETY: every loop in both shaders terminates: each runs to a count taken from the
    // params (elements, elements per thread, iterations per dispatch) or a constant, or
    // halves a stride to zero, or (the family search's `plan`) multiplies a damping of at
    // least 1e-12 by 4 until it passes 1e12 or is NaN; none depends on data that could keep
    // it going.
    unsafe {
        device.create_shader_module_trusted(
            descriptor,
            wgpu::ShaderRuntimeChecks {
                force_loop_bounding: false,
                ..wgpu::ShaderRuntimeChecks::checked()
            },
        )
    }
}

impl Stage {
    pub(super) fn new(
        device: &wgpu::Device,
        stage: &'static str,
        source: &str,
        bindings: &[Binding],
        entry_points: &[&'static str],
    ) -> Stage {
        let module = shader_module(device, &format!("irs.{stage}.shader"), source);
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .zip(0..)
            .map(|(&kind, binding)| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage {
                        read_only: kind == Binding::Read,
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("irs.{stage}.bind_group_layout")),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&format!("irs.{stage}.pipeline_layout")),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines = entry_points
            .iter()
            .map(|&entry| {
                let label = format!("irs.{stage}.{entry}");
                (
                    entry,
                    compute_pipeline(device, &label, &pipeline_layout, &module, entry),
                )
            })
            .collect();
        Stage {
            layout,
            pipeline_layout,
            pipelines,
        }
    }

    /// A pipeline for `entry` of another source with this stage's bindings (a specialized
    /// copy of the stage's shader).
    pub(super) fn specialized(
        &self,
        device: &wgpu::Device,
        label: &str,
        source: &str,
        entry: &str,
    ) -> wgpu::ComputePipeline {
        let module = shader_module(device, label, source);
        compute_pipeline(device, label, &self.pipeline_layout, &module, entry)
    }

    /// The pipeline of `entry`, if the stage compiled it at context creation.
    pub(super) fn pipeline(&self, entry: &str) -> Option<&wgpu::ComputePipeline> {
        self.pipelines
            .iter()
            .find(|(name, _)| *name == entry)
            .map(|(_, pipeline)| pipeline)
    }
}

pub(super) fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Binding {
    Read,
    ReadWrite,
}
