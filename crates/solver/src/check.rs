//! The local-optimality check of a design (`irs-uav check`): perturb it in every way a
//! local move can (phases re-optimized, powers re-water-filled, one slot reassigned, two
//! slots swapped, one waypoint moved and projected back onto the speed limits, every
//! waypoint stepped together along the EE's exact slope) and report the best improvement
//! found, each move scored exactly (f64) like `irs-uav evaluate`.
//!
//! It also bounds the joint schedule-and-power block at the design's trajectory: the
//! Lagrangian dual of [`schedule::dual_bound`] over the phases optimized for every device in
//! every slot, so it says how far any schedule could still be from the design's, not only
//! whether a local move helps.

use serde::Serialize;

use crate::backend::{Kernels, PhaseSettings};
use crate::error::{Error, Result};
use crate::geometry::distance;
use crate::model::{Design, Links, feasibility};
use crate::scenario::Scenario;
use crate::solve::trajectory::{self, DinkelbachSettings};
use crate::solve::waypoints::{self, Local, WaypointMove};
use crate::solve::{phase, power, schedule};

/// What the check tries.
#[derive(Clone, Debug)]
pub struct CheckSettings {
    /// Lengths of the waypoint moves, in m; each waypoint is moved by each length in the
    /// eight horizontal directions (axes and diagonals).
    pub steps_m: Vec<f64>,
    /// The phase solver that re-optimizes phases after a move.
    pub phase: PhaseSettings,
}

/// The shortest waypoint move the check tries, m: below it a move is lost in the rounding
/// of the waypoints' coordinates (hundreds of metres held to about 1e-14 m) or scores a
/// change no f64 EE can show.
pub const MIN_STEP_M: f64 = 1e-6;

/// The longest waypoint move the check tries, m: ten kilometres, beyond any scenario's
/// area, where the projection onto the speed limits still works in f64 (a step of 1e300 m
/// leaves nothing to score).
pub const MAX_STEP_M: f64 = 1e4;

impl CheckSettings {
    /// Refuses waypoint moves outside [`MIN_STEP_M`]..=[`MAX_STEP_M`] (and NaN), naming
    /// `steps_m` and the range, and an empty list.
    pub fn validate(&self) -> Result<()> {
        let allowed =
            || format!("lengths from {MIN_STEP_M:e} m to {MAX_STEP_M:e} m (--steps-m 0.5,2)");
        if self.steps_m.is_empty() {
            return Err(Error::invalid("steps_m", "[]", allowed()));
        }
        match (self.steps_m.iter()).find(|s| !(MIN_STEP_M..=MAX_STEP_M).contains(*s)) {
            Some(bad) => Err(Error::invalid("steps_m", format!("{bad:e}"), allowed())),
            None => Ok(()),
        }
    }
}

/// Refuses a `--fail-above` gate that is not a finite fraction ≥ 0 (NaN would never trip,
/// a negative one would trip with no move improving), naming `fail_above`.
pub fn validate_gate(limit: f64) -> Result<()> {
    if limit.is_finite() && limit >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "fail_above",
            limit,
            "a finite fraction >= 0",
        ))
    }
}

impl Default for CheckSettings {
    fn default() -> Self {
        CheckSettings {
            steps_m: vec![0.5, 2.0],
            phase: PhaseSettings::default(),
        }
    }
}

/// The kinds of move the check tries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoveKind {
    /// Every slot's phases re-optimized for its device (from its own and from co-phasing).
    Phases,
    /// Every device's powers re-water-filled over its slots.
    Powers,
    /// One slot given to another device, with phases optimized for it.
    Reassignment,
    /// The devices of two slots exchanged, with phases optimized for each.
    Swap,
    /// One waypoint moved, projected onto the speed limits, its slot's phases re-optimized.
    Waypoint,
    /// Every waypoint moved at once: the trajectory block's step with the EE's exact slope
    /// (`solve::trajectory::propose`), within trust radii of 1 m down to 1.6 cm, every
    /// slot's phases re-optimized.
    SlopeStep,
}

impl MoveKind {
    /// A short label for tables.
    pub fn label(self) -> &'static str {
        match self {
            MoveKind::Phases => "re-optimize phases",
            MoveKind::Powers => "re-water-fill powers",
            MoveKind::Reassignment => "reassign one slot",
            MoveKind::Swap => "swap two slots",
            MoveKind::Waypoint => "move one waypoint",
            MoveKind::SlopeStep => "step every waypoint along the slope",
        }
    }
}

/// The best move of one kind.
#[derive(Clone, Debug, Serialize)]
pub struct Move {
    /// Its kind.
    pub kind: MoveKind,
    /// What it changes, or that no move of the kind raises the EE.
    pub what: String,
    /// EE of the moved design, exactly, in bit/J (the design's own where none improves).
    pub energy_efficiency_bits_per_j: f64,
    /// EE change against the design, `EE' − EE`, in bit/J (0 where none improves).
    pub ee_change_bits_per_j: f64,
    /// Relative EE change against the design, `EE' / EE − 1`; `None` (left out of the
    /// JSON) when the design's EE is 0, where no relative change is defined.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub improvement: Option<f64>,
    /// Moves of this kind that were scored.
    pub tried: usize,
}

/// What [`check`] found. Every number is finite: where the design's EE is 0 (zero powers,
/// or no throughput), the relative figures are `None` and left out of the JSON, and the
/// absolute ones (`ee_change_bits_per_j`, `best_ee_change_bits_per_j`) say what a move gains.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    /// EE of the design as given, exactly, in bit/J.
    pub energy_efficiency_bits_per_j: f64,
    /// The best move of each kind.
    pub moves: Vec<Move>,
    /// The largest of their relative improvements (0 when none improves; `None` when the
    /// design's EE is 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_improvement: Option<f64>,
    /// The largest of their EE changes, bit/J (0 when none improves).
    pub best_ee_change_bits_per_j: f64,
    /// The EE no schedule with any powers can exceed at the design's trajectory, given the
    /// phases optimized for every device in every slot, in bit/J.
    pub schedule_bound_bits_per_j: f64,
    /// `schedule_bound / EE − 1` (`None` when the design's EE is 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub schedule_gap: Option<f64>,
}

impl CheckReport {
    /// True if a move beats the gate `limit` (a fraction, see [`validate_gate`]): its
    /// relative improvement is above `limit`, or, for a design of EE 0, it raises the EE
    /// at all (an unbounded relative gain).
    pub fn trips(&self, limit: f64) -> bool {
        match self.best_improvement {
            Some(best) => best > limit,
            None => self.best_ee_change_bits_per_j > 0.0,
        }
    }
}

/// `value / base − 1`, or `None` where `base` is 0 (or the quotient is not finite).
fn relative(value: f64, base: f64) -> Option<f64> {
    let r = value / base - 1.0;
    (base > 0.0 && r.is_finite()).then_some(r)
}

/// The design's state that every move starts from.
struct Base<'a> {
    scenario: &'a Scenario,
    links: Links,
    design: &'a Design,
    /// SINR per watt of the served device in each slot, with the design's phases.
    served: Vec<f64>,
    energy_j: f64,
    ee: f64,
}

impl Base<'_> {
    /// Bits per log2 unit of one slot: Δt B.
    fn slot_scale(&self) -> f64 {
        self.scenario.slot_s * self.scenario.bandwidth_hz
    }

    fn budget(&self) -> f64 {
        self.scenario.slots() as f64 * self.scenario.avg_power_w()
    }

    /// Scores `design` exactly as a move of `kind`.
    fn score(&self, kind: MoveKind, what: String, design: &Design, tried: usize) -> Result<Move> {
        feasibility::check(self.scenario, design)?;
        let m = crate::model::exact_metrics(self.scenario, &self.links, design)?;
        let ee = m.energy_efficiency_bits_per_j;
        Ok(Move {
            kind,
            what,
            energy_efficiency_bits_per_j: ee,
            ee_change_bits_per_j: ee - self.ee,
            improvement: relative(ee, self.ee),
            tried,
        })
    }

    /// No move of `kind` raises the EE (or, with `tried` 0, none could be scored).
    fn none(&self, kind: MoveKind, tried: usize) -> Move {
        Move {
            kind,
            what: if tried == 0 {
                "no move could be scored".into()
            } else {
                "none raises the EE".into()
            },
            energy_efficiency_bits_per_j: self.ee,
            ee_change_bits_per_j: 0.0,
            improvement: (self.ee > 0.0).then_some(0.0),
            tried,
        }
    }

    /// The design with `schedule` and `phases`, every device's powers water-filled over its
    /// slots at the ratios `served` (SINR per watt of each slot's device).
    fn with_schedule(&self, schedule: Vec<usize>, served: &[f64], phases: Vec<Vec<f64>>) -> Design {
        let (power_w, _) = power::allocate(
            &schedule,
            served,
            self.scenario.devices(),
            self.scenario.avg_power_w(),
            self.scenario.max_power_w(),
        );
        Design {
            trajectory: self.design.trajectory.clone(),
            schedule,
            power_w,
            irs_phases_rad: phases,
        }
    }
}

/// Checks `design` (feasible for `scenario`) for local optimality; see the module docs.
pub fn check(
    scenario: &Scenario,
    design: &Design,
    kernels: &dyn Kernels,
    settings: &CheckSettings,
) -> Result<CheckReport> {
    settings.validate()?;
    scenario.validate()?;
    feasibility::check(scenario, design).map_err(|e| {
        Error::invalid(
            "design",
            "the given design",
            format!("a design feasible for its scenario ({e})"),
        )
    })?;
    let links = Links::new(scenario);
    let positions = &design.trajectory[1..];
    let gains = crate::model::exact::channel_gains(&links, positions, &design.irs_phases_rad);
    let served = (0..scenario.slots())
        .map(|n| {
            let k = design.schedule[n];
            gains.sinr(&links, 1.0, k, n)
        })
        .collect();
    let metrics = crate::model::exact_metrics(scenario, &links, design)?;
    let base = Base {
        scenario,
        links,
        design,
        served,
        energy_j: metrics.energy_j,
        ee: metrics.energy_efficiency_bits_per_j,
    };
    let candidates = candidate_phases(&base, kernels, &settings.phase)?;
    let mut moves = vec![phase_move(&base, &candidates)?, power_move(&base)?];
    moves.extend(schedule_moves(&base, &candidates)?);
    moves.push(waypoint_move(&base, kernels, settings)?);
    moves.push(slope_move(&base, kernels, &settings.phase)?);
    let best_change = (moves.iter())
        .map(|m| m.ee_change_bits_per_j)
        .fold(0.0, f64::max);
    let bound = schedule_bound(&base, &candidates);
    Ok(CheckReport {
        energy_efficiency_bits_per_j: base.ee,
        best_improvement: (base.ee > 0.0).then(|| {
            (moves.iter())
                .filter_map(|m| m.improvement)
                .fold(0.0, f64::max)
        }),
        moves,
        best_ee_change_bits_per_j: best_change,
        schedule_bound_bits_per_j: bound,
        schedule_gap: relative(bound, base.ee),
    })
}

/// Phases optimized for every device in every slot (`[k][n]`, the better of a start from
/// the slot's design phases and one from co-phasing), and their ratios. Empty phases where
/// there is no IRS.
struct CandidatePhases {
    phases: Vec<Vec<Vec<f64>>>,
    ratios: Vec<Vec<f64>>,
}

fn candidate_phases(
    base: &Base,
    kernels: &dyn Kernels,
    settings: &PhaseSettings,
) -> Result<CandidatePhases> {
    let design = base.design;
    let positions = &design.trajectory[1..];
    let (k, n) = (base.scenario.devices(), positions.len());
    let devices: Vec<usize> = (0..k).flat_map(|d| std::iter::repeat_n(d, n)).collect();
    let all_positions: Vec<[f64; 3]> = (0..k).flat_map(|_| positions.iter().copied()).collect();
    let init: Vec<Vec<f64>> = (0..k)
        .flat_map(|_| design.irs_phases_rad.iter().cloned())
        .collect();
    let out = phase::optimized_or_fixed(
        kernels,
        &base.links,
        &all_positions,
        &devices,
        &init,
        Some(settings),
    )?;
    let mut out = out.into_iter();
    let mut phases = Vec::with_capacity(k);
    let mut ratios = Vec::with_capacity(k);
    for _ in 0..k {
        let (p, r): (Vec<_>, Vec<_>) = out.by_ref().take(n).unzip();
        phases.push(p);
        ratios.push(r);
    }
    Ok(CandidatePhases { phases, ratios })
}

/// Every slot's phases replaced by its device's re-optimized ones where they are better.
fn phase_move(base: &Base, candidates: &CandidatePhases) -> Result<Move> {
    let design = base.design;
    let mut served = base.served.clone();
    let mut phases = design.irs_phases_rad.clone();
    let mut changed = 0;
    for (n, &k) in design.schedule.iter().enumerate() {
        // A gain below 1e-6 is the phase iterations' stopping rule (1e-7 per step), not a
        // better design.
        if candidates.ratios[k][n] > served[n] * (1.0 + 1e-6) {
            served[n] = candidates.ratios[k][n];
            phases[n] = candidates.phases[k][n].clone();
            changed += 1;
        }
    }
    let n = served.len();
    if changed == 0 {
        return Ok(base.none(MoveKind::Phases, n));
    }
    let moved = base.with_schedule(design.schedule.clone(), &served, phases);
    let what = format!("{changed} of {n} slots get better phases");
    base.score(MoveKind::Phases, what, &moved, n)
}

fn power_move(base: &Base) -> Result<Move> {
    let design = base.design;
    let moved = base.with_schedule(
        design.schedule.clone(),
        &base.served,
        design.irs_phases_rad.clone(),
    );
    let m = base.score(
        MoveKind::Powers,
        "every device re-water-filled".into(),
        &moved,
        1,
    )?;
    Ok(if m.ee_change_bits_per_j > 0.0 {
        m
    } else {
        base.none(MoveKind::Powers, 1)
    })
}

/// The best single reassignment and the best swap, scanned exhaustively by
/// [`schedule::best_moves`] at the ratios of the design's own phases (served) and of the
/// optimized ones (every other device), then scored exactly.
fn schedule_moves(base: &Base, candidates: &CandidatePhases) -> Result<Vec<Move>> {
    let design = base.design;
    let n = design.schedule.len();
    let k = base.scenario.devices();
    let mut ratios = candidates.ratios.clone();
    for (slot, &d) in design.schedule.iter().enumerate() {
        ratios[d][slot] = base.served[slot];
    }
    let best = schedule::best_moves(
        &design.schedule,
        &ratios,
        base.budget(),
        base.scenario.max_power_w(),
        &base.scenario.demands_log2(),
    );
    // The design with each (slot, device) of `moves` handed over, with the phases and ratio
    // optimized for that device, and every device re-water-filled.
    let handed = |moves: &[(usize, usize)]| {
        let (mut schedule, mut served) = (design.schedule.clone(), base.served.clone());
        let mut phases = design.irs_phases_rad.clone();
        for &(slot, to) in moves {
            schedule[slot] = to;
            served[slot] = ratios[to][slot];
            phases[slot] = candidates.phases[to][slot].clone();
        }
        base.with_schedule(schedule, &served, phases)
    };
    let mut moves = Vec::new();
    let tried = n * k.saturating_sub(1);
    moves.push(match best.reassignment {
        None => base.none(MoveKind::Reassignment, tried),
        Some((_, slot, to)) => {
            let what = format!("slot {slot}: device {} → {to}", design.schedule[slot]);
            base.score(MoveKind::Reassignment, what, &handed(&[(slot, to)]), tried)?
        }
    });
    let tried = n * n.saturating_sub(1) / 2;
    moves.push(match best.swap {
        None => base.none(MoveKind::Swap, tried),
        Some((_, i, j)) => {
            let (a, b) = (design.schedule[i], design.schedule[j]);
            let what = format!("slots {i} (device {a}) and {j} (device {b})");
            base.score(MoveKind::Swap, what, &handed(&[(i, b), (j, a)]), tried)?
        }
    });
    Ok(moves)
}

/// Every interior waypoint moved by each step in eight directions (axes and diagonals),
/// projected back onto the speed limits of its two slots; the moved slot's phases are
/// re-optimized (both starts) and its device's powers re-water-filled. The best is scored
/// exactly.
fn waypoint_move(base: &Base, kernels: &dyn Kernels, settings: &CheckSettings) -> Result<Move> {
    let directions: Vec<[f64; 2]> = (0..8)
        .map(|i| {
            let a = i as f64 * std::f64::consts::FRAC_PI_4;
            [a.cos(), a.sin()]
        })
        .collect();
    let local = Local {
        scenario: base.scenario,
        design: base.design,
        served: &base.served,
        energy_j: base.energy_j,
        throughput_bits: base.ee * base.energy_j,
    };
    let mut tried = 0;
    let mut best: Option<(f64, WaypointMove)> = None;
    for &step in &settings.steps_m {
        let found = waypoints::best_moves(
            kernels,
            &base.links,
            &local,
            base.ee,
            step,
            &directions,
            Some(&settings.phase),
        )?;
        tried += found.tried;
        for (ee, m) in found.best.into_iter().flatten() {
            if best.as_ref().is_none_or(|(b, _)| ee > *b) {
                best = Some((ee, m));
            }
        }
    }
    let Some((_, m)) = best else {
        return Ok(base.none(MoveKind::Waypoint, tried));
    };
    let what = format!(
        "waypoint {} by {:.3} m to ({:.3}, {:.3})",
        m.waypoint,
        distance(&m.position, &base.design.trajectory[m.waypoint]),
        m.position[0],
        m.position[1]
    );
    let moved = local.apply(std::slice::from_ref(&m));
    base.score(MoveKind::Waypoint, what, &moved, tried)
}

/// Trust radii of the slope move, m: from steps of metres, where the slope's model can still
/// hold far from a converged design, down to the centimetres it holds within near one.
const SLOPE_RADII_M: [f64; 4] = [1.0, 0.25, 0.0625, 0.015625];

/// The trajectory block's SCA step with the exact slope, at each of [`SLOPE_RADII_M`]: every
/// waypoint moves (within the speed limits), every slot's phases are re-optimized (both
/// starts), the powers and the schedule stay. The best that meets the demands is scored
/// exactly. This is the move that a design from the bound model alone misses: its SCA stops
/// where the model's slope vanishes, not the EE's.
fn slope_move(base: &Base, kernels: &dyn Kernels, settings: &PhaseSettings) -> Result<Move> {
    let (scenario, links, design) = (base.scenario, &base.links, base.design);
    let dinkelbach = DinkelbachSettings::default();
    let mut tried = 0;
    let mut best: Option<(f64, Design, f64)> = None;
    for radius in SLOPE_RADII_M {
        let proposal = match trajectory::propose(scenario, links, design, radius, &dinkelbach, true)
        {
            Ok(Some(p)) => p,
            Ok(None) => break, // the design moves no bits
            Err(Error::SolverFailed { .. }) => continue,
            Err(e) => return Err(e),
        };
        let trajectory = proposal.trajectory;
        let positions = &trajectory[1..];
        let init = &design.irs_phases_rad;
        let schedule = &design.schedule;
        let irs_phases_rad =
            phase::optimized_or_fixed(kernels, links, positions, schedule, init, Some(settings))?
                .into_iter()
                .map(|(phases, _)| phases)
                .collect();
        let moved = Design {
            trajectory: trajectory.clone(),
            irs_phases_rad,
            ..design.clone()
        };
        tried += 1;
        if feasibility::check(scenario, &moved).is_err() {
            continue;
        }
        let gains = crate::model::exact::channel_gains(links, positions, &moved.irs_phases_rad);
        let eval = crate::model::metrics::evaluate(scenario, links, &moved, &gains);
        let ee = eval.metrics.energy_efficiency_bits_per_j;
        let meets = feasibility::check_demands(scenario, &moved, &eval.slot_bits).is_ok();
        if meets && ee > base.ee && best.as_ref().is_none_or(|(b, ..)| ee > *b) {
            best = Some((ee, moved, radius));
        }
    }
    let Some((_, moved, radius)) = best else {
        return Ok(base.none(MoveKind::SlopeStep, tried));
    };
    let longest = (moved.trajectory.iter())
        .zip(&design.trajectory)
        .map(|(a, b)| distance(a, b))
        .fold(0.0, f64::max);
    let what = format!("every waypoint, trust radius {radius:.3} m (longest move {longest:.3} m)");
    base.score(MoveKind::SlopeStep, what, &moved, tried)
}

/// The dual bound of the joint schedule-and-power block at the design's trajectory, as an
/// EE in bit/J: every device judged with its optimized phases, or the design's own where
/// those are better.
fn schedule_bound(base: &Base, candidates: &CandidatePhases) -> f64 {
    let mut ratios = candidates.ratios.clone();
    for (slot, &d) in base.design.schedule.iter().enumerate() {
        ratios[d][slot] = ratios[d][slot].max(base.served[slot]);
    }
    let bound = schedule::dual_bound(&ratios, base.budget(), base.scenario.max_power_w(), 200);
    bound.value * base.slot_scale() / base.energy_j
}

/// A relative change as the table shows it; with no relative change (a design of EE 0),
/// the EE change in kbit/J.
fn change_text(relative: Option<f64>, change_bits_per_j: f64) -> String {
    match relative {
        Some(r) => format!("{:+.4} %", 100.0 * r),
        None => format!("{:+.4} kbit/J", change_bits_per_j / 1e3),
    }
}

/// The report as a Markdown table, with the bound below it. For a design of EE 0 the
/// changes are given in kbit/J, since no relative change from 0 is defined.
pub fn markdown(report: &CheckReport) -> String {
    let kbit = |ee: f64| ee / 1e3;
    let mut out = format!(
        "design EE {:.4} kbit/J\n\n| move | tried | best found | EE (kbit/J) | change |\n|---|---:|---|---:|---:|\n",
        kbit(report.energy_efficiency_bits_per_j)
    );
    for m in &report.moves {
        out += &format!(
            "| {} | {} | {} | {:.4} | {} |\n",
            m.kind.label(),
            m.tried,
            m.what,
            kbit(m.energy_efficiency_bits_per_j),
            change_text(m.improvement, m.ee_change_bits_per_j)
        );
    }
    let gap = match report.schedule_gap {
        Some(gap) => format!("the design is within {:.4} % of it", 100.0 * gap),
        None => "the design's EE is 0, so no relative gap is defined".into(),
    };
    out += &format!(
        "\nbest improvement found: {}\nschedule-and-power bound at this trajectory: {:.4} kbit/J ({gap})\n",
        change_text(report.best_improvement, report.best_ee_change_bits_per_j),
        kbit(report.schedule_bound_bits_per_j),
    );
    out
}
