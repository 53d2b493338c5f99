//! The shader modules and their variants.
//!
//! Kernels come in families, each a few files under `crates/kernels/shaders/` (`crates/kernels/shaders/<kernel>/`, the
//! twin of `backend/cpu/<kernel>.rs`) over the shared `crates/kernels/shaders/common.wgsl`. A module is
//! compiled from one [`ShaderVariant`]: its [prelude](ShaderVariant::prelude) of `const`
//! declarations (workgroup size, jammers, resident elements), then `common.wgsl`, then its
//! family's files, so that each module holds only the bindings and workgroup memory its
//! entry points use. `tests/it/shaders.rs` validates [every variant](ShaderVariant::all) with
//! naga.

use super::layout::{FamilyState, MAX_JAMMERS, SlotState};

/// One file under `crates/kernels/shaders/`, as the crate embeds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShaderFile {
    /// The path under `crates/kernels/shaders/`.
    pub path: &'static str,
    /// The file's text.
    pub text: &'static str,
}

macro_rules! shader_file {
    ($path:literal) => {
        ShaderFile {
            path: $path,
            text: include_str!(concat!("../../../shaders/", $path)),
        }
    };
}

/// `crates/kernels/shaders/common.wgsl`: the steering and near-field code, the complex helpers and the
/// reductions, in every module.
pub const COMMON: ShaderFile = shader_file!("common.wgsl");
const GAINS: ShaderFile = shader_file!("channel_gain/gains.wgsl");
const SLOT: ShaderFile = shader_file!("phase_mm/slot.wgsl");
const STREAMING: ShaderFile = shader_file!("phase_mm/streaming.wgsl");
const RESIDENT: ShaderFile = shader_file!("phase_mm/resident.wgsl");
const TRACK: ShaderFile = shader_file!("phase_family/track.wgsl");
const FAMILY_STREAMING: ShaderFile = shader_file!("phase_family/streaming.wgsl");
const FAMILY_RESIDENT: ShaderFile = shader_file!("phase_family/resident.wgsl");

/// Invocations per workgroup of the element loops outside the resident tiers
/// (`WORKGROUP_SIZE` in the channel gains' and the streaming phase kernels' preludes).
pub const WORKGROUP_SIZE: u32 = 256;

pub use crate::backend::adapters::PhaseKernel;

impl PhaseKernel {
    /// The kernel for an adapter of this type.
    pub(super) fn for_device(kind: wgpu::DeviceType) -> PhaseKernel {
        match kind {
            wgpu::DeviceType::Cpu => PhaseKernel::Resident,
            _ => PhaseKernel::Streaming,
        }
    }
}

/// A kernel family: the files of one shader module, after `common.wgsl`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShaderFamily {
    /// `cascade_sums` and `finish_gains`; `finish_channels` and `weighted_cascades` for the
    /// robust phase step.
    ChannelGain,
    /// The phase update's `start`, `iterate` and `finish`.
    Streaming,
    /// The phase update's `iterate_resident`, per [`ResidentTier`].
    Resident,
    /// The family search's `iterate_family` (with the streaming kernels it steps from).
    Family,
    /// The family search's `iterate_family_resident`, per [`ResidentTier`].
    FamilyResident,
}

impl ShaderFamily {
    /// Every family.
    pub const ALL: [ShaderFamily; 5] = [
        ShaderFamily::ChannelGain,
        ShaderFamily::Streaming,
        ShaderFamily::Resident,
        ShaderFamily::Family,
        ShaderFamily::FamilyResident,
    ];

    /// The module's files after `common.wgsl`, in order.
    pub fn files(self) -> &'static [ShaderFile] {
        match self {
            ShaderFamily::ChannelGain => &[GAINS],
            ShaderFamily::Streaming => &[SLOT, STREAMING],
            ShaderFamily::Resident => &[SLOT, RESIDENT],
            ShaderFamily::Family => &[SLOT, STREAMING, TRACK, FAMILY_STREAMING],
            ShaderFamily::FamilyResident => &[SLOT, RESIDENT, TRACK, FAMILY_RESIDENT],
        }
    }

    /// The entry points the host dispatches from this family's module.
    pub fn entry_points(self) -> &'static [&'static str] {
        match self {
            ShaderFamily::ChannelGain => &[
                "cascade_sums",
                "finish_gains",
                "finish_channels",
                "weighted_cascades",
            ],
            ShaderFamily::Streaming => &["start", "iterate", "finish"],
            ShaderFamily::Resident => &["iterate_resident"],
            ShaderFamily::Family => &["iterate_family"],
            ShaderFamily::FamilyResident => &["iterate_family_resident"],
        }
    }

    /// Whether the module is compiled per [`ResidentTier`] (it declares `RESIDENT`).
    pub fn resident(self) -> bool {
        matches!(self, ShaderFamily::Resident | ShaderFamily::FamilyResident)
    }
}

/// One compilable shader module: a family with the sizes its prelude declares.
///
/// The phase kernels are compiled for the scenario's number of jammers J (`JAMMERS`, which
/// sizes their sums and loops), the resident ones for a tier as well (`WORKGROUP_SIZE` and
/// `RESIDENT`); the channel gains take any number of sources and have no `JAMMERS`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShaderVariant {
    family: ShaderFamily,
    /// J for the phase kernels, 0 for the channel gains.
    jammers: usize,
    /// The resident families' tier.
    tier: Option<ResidentTier>,
}

impl ShaderVariant {
    /// The channel gains' module.
    pub const CHANNEL_GAIN: ShaderVariant = ShaderVariant {
        family: ShaderFamily::ChannelGain,
        jammers: 0,
        tier: None,
    };

    /// A phase kernel for `jammers` jammers (1 to [`MAX_JAMMERS`]): plain and adaptive MM,
    /// or the family search if `family_search`; resident on `tier` if one is given, else
    /// streaming.
    pub fn phase(tier: Option<ResidentTier>, family_search: bool, jammers: usize) -> ShaderVariant {
        let family = match (tier.is_some(), family_search) {
            (false, false) => ShaderFamily::Streaming,
            (true, false) => ShaderFamily::Resident,
            (false, true) => ShaderFamily::Family,
            (true, true) => ShaderFamily::FamilyResident,
        };
        ShaderVariant {
            family,
            jammers,
            tier,
        }
    }

    /// Every variant the host can build: the channel gains, and each phase family for every
    /// J from 1 to [`MAX_JAMMERS`] (the resident ones on every tier).
    pub fn all() -> Vec<ShaderVariant> {
        let mut all = vec![ShaderVariant::CHANNEL_GAIN];
        for jammers in 1..=MAX_JAMMERS {
            for family_search in [false, true] {
                all.push(ShaderVariant::phase(None, family_search, jammers));
                for tier in RESIDENT_TIERS {
                    all.push(ShaderVariant::phase(Some(tier), family_search, jammers));
                }
            }
        }
        all
    }

    /// The family whose files follow the prelude.
    pub fn family(&self) -> ShaderFamily {
        self.family
    }

    /// `JAMMERS` (0: the channel gains, which declare none).
    pub fn jammers(&self) -> usize {
        self.jammers
    }

    /// The resident tier, for the resident families.
    pub fn tier(&self) -> Option<ResidentTier> {
        self.tier
    }

    /// `WORKGROUP_SIZE`: the tier's, else 256 (the streaming kernels and the channel gains).
    pub fn workgroup_size(&self) -> u32 {
        self.tier.map_or(WORKGROUP_SIZE, |t| t.workgroup_size)
    }

    /// The `const` declarations the family's files take from the host.
    pub fn prelude(&self) -> String {
        let mut prelude = format!(
            "// The prelude of {self:?}.\nconst WORKGROUP_SIZE: u32 = {}u;\n",
            self.workgroup_size()
        );
        if self.family != ShaderFamily::ChannelGain {
            prelude += &format!("const JAMMERS: u32 = {}u;\n", self.jammers);
            // The practical law's element update lives in the streaming modules only: the
            // host runs no resident kernel under that law, and on lavapipe the update's code
            // in a resident module (never run) broke its ideal-law results at M = 4 096.
            prelude += &format!("const PRACTICAL_LAW: bool = {};\n", self.tier.is_none());
        }
        if let Some(tier) = self.tier {
            prelude += &format!("const RESIDENT: u32 = {}u;\n", tier.resident);
        }
        prelude + "\n"
    }

    /// The module's source: the prelude, `common.wgsl`, then the family's files.
    pub fn source(&self) -> String {
        let mut source = self.prelude();
        for file in std::iter::once(&COMMON).chain(self.family.files()) {
            source += file.text;
        }
        source
    }

    /// The label of `entry`'s pipeline in this variant.
    pub fn label(&self, entry: &str) -> String {
        let stage = match self.family {
            ShaderFamily::ChannelGain => "channel_gain",
            _ => "phase_mm",
        };
        match (self.tier, self.family) {
            (Some(t), _) => format!(
                "irs.{stage}.{entry}.{}x{}.j{}",
                t.workgroup_size, t.resident, self.jammers
            ),
            (None, ShaderFamily::ChannelGain) => format!("irs.{stage}.{entry}"),
            (None, _) => format!("irs.{stage}.{entry}.j{}", self.jammers),
        }
    }
}

/// One compiled size of `iterate_resident`: `workgroup_size` invocations holding up to
/// `resident` elements each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ResidentTier {
    /// Invocations per workgroup (one workgroup per slot).
    pub workgroup_size: u32,
    /// Elements each invocation holds in private memory; the tier holds up to
    /// `workgroup_size · resident` elements.
    pub resident: u32,
}

/// The tiers, smallest first; a phase update takes the first that holds its array.
///
/// On a CPU adapter each 8 invocations are one coroutine that every barrier switches, so
/// fewer invocations holding more elements each run faster, as far as the compile allows: a
/// tier compiles on its first dispatch (then from Mesa's disk cache), in a time that grows
/// faster than its private arrays. Hence small tiers for small arrays, so that a first solve
/// pays only for the compile it needs, and above 16 384 elements 256 elements per invocation,
/// in 256 and then 1 024 invocations, so that only arrays above 2^18 pay for the largest
/// compile. The measurements behind each tier are in `docs/gpu-bench.md`, "Tier choice".
pub const RESIDENT_TIERS: [ResidentTier; 6] = [
    ResidentTier::new(16, 64),
    ResidentTier::new(64, 64),
    ResidentTier::new(128, 128),
    ResidentTier::new(256, 256),
    ResidentTier::new(1024, 256),
    ResidentTier::new(1024, 1024),
];

impl ResidentTier {
    const fn new(workgroup_size: u32, resident: u32) -> ResidentTier {
        ResidentTier {
            workgroup_size,
            resident,
        }
    }

    /// The largest array this tier holds.
    pub fn capacity(&self) -> usize {
        self.workgroup_size as usize * self.resident as usize
    }

    /// The workgroup memory of this tier's modules with `jammers` jammers: 1 + J complex
    /// sums per invocation for the reduction, the slot state, and the family search's
    /// track, kind and trial parameters.
    pub(super) fn workgroup_bytes(&self, jammers: usize) -> u64 {
        let sums = 8 * (1 + jammers) as u64;
        let family = size_of::<FamilyState>() + 4 * (1 + 2 * MAX_JAMMERS + 2);
        sums * self.workgroup_size as u64 + (size_of::<SlotState>() + family) as u64
    }
}
