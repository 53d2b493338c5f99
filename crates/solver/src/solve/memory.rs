//! How much host memory a solve needs, so that one that cannot fit is refused before it
//! starts, with the figures, instead of being killed hours in.
//!
//! At large N·M a solve's memory is its IRS phases: f64, N·M per copy, and a few copies
//! alive at once (the design, a candidate, the phase block's starts and its two results).
//! The constants below are set above the peaks measured on full solves of setup (a) at
//! M = 2^20 (docs/performance.md, "Memory").

use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// Host bytes a solve holds per phase value (N·M) beyond its fixed part: six f64 copies,
/// above the measured figure (docs/performance.md, "Memory") for the paths not measured.
pub const BYTES_PER_PHASE_VALUE: u64 = 48;
/// Host bytes per source–IRS response entry ((K + J)·M): the f64 responses (16 bytes) and
/// the cascades built from them, with room to spare.
pub const BYTES_PER_RESPONSE_VALUE: u64 = 64;
/// What a solve holds whatever its size: the program, the solvers' workspaces, a GPU
/// context and its chunked buffers (docs/performance.md, "Memory": lavapipe's device
/// buffers are host memory, and the bytes per phase value to spare cover its larger fixed
/// part at large N·M). Small enough that the paper's scenario is not refused on a small or
/// busy machine.
pub const FIXED_BYTES: u64 = 1 << 29;

/// The host memory a solve of `scenario` needs at its peak, in bytes (an estimate, set above
/// the peaks measured in docs/performance.md, "Memory"):
/// the fixed part, the phases, the responses, and the K·N·M candidate phases the scheduling
/// block keeps where they are at most `candidate_phase_budget`
/// ([`super::SolveOptions::candidate_phase_budget`]; above it, it keeps none).
pub fn needed_bytes(scenario: &Scenario, candidate_phase_budget: usize) -> u64 {
    let (n, m) = (scenario.slots() as u64, scenario.elements() as u64);
    let k = scenario.devices() as u64;
    let sources = k + scenario.jammer_list().len() as u64;
    let phases = n.saturating_mul(m);
    let candidates = k.saturating_mul(phases);
    let kept = if candidates <= candidate_phase_budget as u64 {
        candidates
    } else {
        0
    };
    FIXED_BYTES
        .saturating_add(BYTES_PER_PHASE_VALUE.saturating_mul(phases))
        .saturating_add(BYTES_PER_RESPONSE_VALUE.saturating_mul(sources.saturating_mul(m)))
        .saturating_add(8u64.saturating_mul(kept))
}

/// The memory the operating system says is available now, in bytes; `None` where it cannot
/// tell (then nothing is refused).
pub fn available_bytes() -> Option<u64> {
    use sysinfo::{MemoryRefreshKind, RefreshKind, System};
    let system = System::new_with_specifics(
        RefreshKind::nothing().with_memory(MemoryRefreshKind::nothing().with_ram()),
    );
    Some(system.available_memory()).filter(|&b| b > 0)
}

/// Refuses a solve that needs more than `available` bytes ([`needed_bytes`]), with both
/// figures and what to change.
pub fn check(scenario: &Scenario, candidate_phase_budget: usize, available: u64) -> Result<()> {
    let needed = needed_bytes(scenario, candidate_phase_budget);
    if needed <= available {
        return Ok(());
    }
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    Err(Error::OutOfMemory {
        needed: format!("{:.1} GiB", gib(needed)),
        available: format!("{:.1} GiB", gib(available)),
        what: format!(
            "N·M = {} · {} phase values at about {BYTES_PER_PHASE_VALUE} bytes each",
            scenario.slots(),
            scenario.elements()
        ),
    })
}
