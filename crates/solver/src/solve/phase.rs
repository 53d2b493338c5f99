//! IRS phase block: per slot, the phases that maximize the served device's SINR, computed by
//! the backend's Dinkelbach-MM kernel for all slots at once; with b-bit phase shifters
//! (`irs_phase_bits`), then put on the 2^b grid by [`quantize`] on the host, in f64.

use num_complex::Complex64;
use rayon::prelude::*;

use crate::backend::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask};
use crate::error::Result;
use crate::model::Links;
use crate::model::amplitude::{LEVELS, coarse_to_fine};
use crate::model::channel::Source;
use crate::scenario::MAX_JAMMERS;

/// Most sweeps of [`quantize`]'s element-wise refinement.
pub const MAX_REFINE_SWEEPS: usize = 50;
/// Common rotations of the continuous phases [`quantize`] rounds from.
pub const ROTATIONS: usize = 4;
/// [`quantize`] also tries every pair of elements at every pair of levels when one such pass
/// is at most this many evaluations (M (M − 1)/2 · 4^b: M ≤ 8 up to b = 4, M ≤ 90 at b = 1).
/// On large arrays each element moves the SINR little and single-element sweeps suffice.
pub const PAIR_BUDGET: usize = 1 << 14;

/// The amplitudes a grid search tracks: index 0 the device's s_k, then each jammer's s_j
/// (times √p_j); entries past the scenario's J stay zero.
type Sums = [Complex64; 1 + MAX_JAMMERS];

/// One slot's SINR as a function of the grid levels: s_k = c_k + Σ x_k,i u_l(i), each
/// s_j = √p_j (c_j + Σ x_j,i u_l(i)), SINR per watt |s_k|² / (Σ_j |s_j|² + σ²).
struct Grid<'a> {
    links: &'a Links,
    /// Per element: the device's cascade, then each jammer's (times √p_j).
    x: Vec<Sums>,
    /// The direct links in the same order.
    c: Sums,
    unit: Vec<Complex64>,
}

impl Grid<'_> {
    fn ratio(&self, s: &Sums) -> f64 {
        let jamming: f64 = s[1..].iter().map(|z| z.norm_sqr()).sum();
        self.links.sinr(1.0, s[0].norm_sqr(), jamming)
    }

    fn sums(&self, level: &[usize]) -> Sums {
        let mut s = self.c;
        for (x, &l) in self.x.iter().zip(level) {
            for (s, x) in s.iter_mut().zip(x) {
                *s += x * self.unit[l];
            }
        }
        s
    }

    /// The sums with element i at level l instead of its own.
    fn with(&self, s: &Sums, level: &[usize], i: usize, l: usize) -> Sums {
        let d = self.unit[l] - self.unit[level[i]];
        std::array::from_fn(|a| s[a] + self.x[i][a] * d)
    }

    /// Element i's best level with the others held. Under the practical model, the scan of
    /// `Grid::scanned_level`. Under the ideal one, with u = e^{jφ} the SINR is
    /// (A + Re(B u)) / (C + Re(D u)), a ratio of sinusoids in φ with one maximum and one
    /// minimum on the circle, so the best level is a grid neighbour of a stationary point:
    /// P sin φ + Q cos φ + R = 0 (docs/model.md, "b-bit phase shifters"). O(J) per element
    /// whatever b.
    fn best_level(&self, s: &Sums, level: &[usize], i: usize) -> usize {
        let levels = self.unit.len();
        if !self.links.amplitude.is_ideal() {
            return self.scanned_level(s, level, i);
        }
        let u = self.unit[level[i]];
        let x = &self.x[i];
        let rest: Sums = std::array::from_fn(|a| s[a] - x[a] * u);
        let a = rest[0].norm_sqr() + x[0].norm_sqr();
        let b = 2.0 * rest[0].conj() * x[0];
        let c = self.links.interference_w(
            rest[1..]
                .iter()
                .zip(&x[1..])
                .map(|(r, x)| r.norm_sqr() + x.norm_sqr())
                .sum::<f64>(),
        );
        let d: Complex64 = rest[1..]
            .iter()
            .zip(&x[1..])
            .map(|(r, x)| 2.0 * r.conj() * x)
            .sum();
        // Re(B e^{jφ}) = B.re cos φ − B.im sin φ.
        let (b1, b2, d1, d2) = (b.re, -b.im, d.re, -d.im);
        let (p, q, r) = (a * d1 - b1 * c, b2 * c - a * d2, b2 * d1 - b1 * d2);
        let amplitude = p.hypot(q);
        let value = |l: usize| self.ratio(&self.with(s, level, i, l));
        let mut best = (value(level[i]), level[i]);
        let mut consider = |l: usize| {
            let v = value(l);
            if v > best.0 {
                best = (v, l);
            }
        };
        if amplitude > 0.0 && r.abs() <= amplitude {
            let psi = p.atan2(q); // P sin φ + Q cos φ = amplitude · cos(φ − ψ)
            let spread = (-r / amplitude).acos();
            let step = std::f64::consts::TAU / levels as f64;
            for phi in [psi + spread, psi - spread] {
                let below = (phi / step).rem_euclid(levels as f64).floor() as usize % levels;
                consider(below);
                consider((below + 1) % levels);
            }
        } else {
            (0..levels).for_each(consider); // flat or degenerate: look at every level
        }
        best.1
    }

    /// Element i's best level under the practical law, where β(θ) couples the amplitude to
    /// the phase and no closed form exists: every level of a b-bit grid; on the
    /// [`LEVELS`](crate::model::amplitude::LEVELS) levels of continuous phases, the search of
    /// [`coarse_to_fine`]. The element keeps its level unless another scores higher.
    fn scanned_level(&self, s: &Sums, level: &[usize], i: usize) -> usize {
        let levels = self.unit.len();
        let value = self.level_value(s, level, i);
        let mut best = (value(level[i]), level[i]);
        let mut consider = |l: usize| {
            let v = value(l);
            if v > best.0 {
                best = (v, l);
            }
        };
        if levels < LEVELS {
            (0..levels).for_each(consider);
        } else {
            consider(coarse_to_fine(levels, &value).1);
        }
        best.1
    }

    /// Element i's level after a climb from its own: one level at a time toward the higher
    /// SINR, while it rises. Cheap once the sweeps have settled, where each element moves a
    /// level or two; [`Grid::scanned_level`] finds the element's best level anywhere.
    fn climbed_level(&self, s: &Sums, level: &[usize], i: usize) -> usize {
        let levels = self.unit.len();
        let value = self.level_value(s, level, i);
        let here = level[i];
        let mut best = (value(here), here);
        for dir in [1, levels - 1] {
            let mut l = (here + dir) % levels;
            while l != here {
                let v = value(l);
                if v <= best.0 {
                    break;
                }
                best = (v, l);
                l = (l + dir) % levels;
            }
            if best.1 != here {
                break;
            }
        }
        best.1
    }

    /// The SINR as a function of element i's level, the others held: with r the sums
    /// without element i, (a + Re(b u) + c |u|²) / (d + Re(e u) + f |u|²), a dozen flops
    /// per level.
    fn level_value(&self, s: &Sums, level: &[usize], i: usize) -> impl Fn(usize) -> f64 + '_ {
        let x = &self.x[i];
        let u0 = self.unit[level[i]];
        let rest: Sums = std::array::from_fn(|q| s[q] - x[q] * u0);
        let (a, b, c) = (
            rest[0].norm_sqr(),
            2.0 * rest[0].conj() * x[0],
            x[0].norm_sqr(),
        );
        let (mut d, mut e, mut f) = (self.links.noise_floor_w(), Complex64::new(0.0, 0.0), 0.0);
        for (r, x) in rest[1..].iter().zip(&x[1..]) {
            d += r.norm_sqr();
            e += 2.0 * r.conj() * x;
            f += x.norm_sqr();
        }
        move |l: usize| {
            let u = self.unit[l];
            let power = u.norm_sqr();
            (a + (b * u).re + c * power) / (d + (e * u).re + f * power)
        }
    }

    /// Element-wise ascent: each element in turn takes its best level, until a sweep
    /// changes nothing. Returns whether any element changed.
    fn single_sweeps(&self, level: &mut [usize]) -> bool {
        let mut any = false;
        for _ in 0..MAX_REFINE_SWEEPS {
            let mut s = self.sums(level);
            let mut changed = false;
            for i in 0..level.len() {
                let l = self.best_level(&s, level, i);
                if l != level[i] {
                    s = self.with(&s, level, i, l);
                    level[i] = l;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            any = true;
        }
        any
    }

    /// The best change of two elements' levels at once, applied if it raises the SINR.
    fn best_pair(&self, level: &mut [usize]) -> bool {
        let s = self.sums(level);
        let mut best = (self.ratio(&s), None);
        for i in 0..level.len() {
            for j in i + 1..level.len() {
                for li in 0..self.unit.len() {
                    let si = self.with(&s, level, i, li);
                    for lj in 0..self.unit.len() {
                        let r = self.ratio(&self.with(&si, level, j, lj));
                        if r > best.0 {
                            best = (r, Some((i, li, j, lj)));
                        }
                    }
                }
            }
        }
        match best.1 {
            Some((i, li, j, lj)) => {
                (level[i], level[j]) = (li, lj);
                true
            }
            None => false,
        }
    }
}

impl Grid<'_> {
    /// The grid search of `task`'s slot over `levels` phase levels.
    fn of<'a>(links: &'a Links, task: &PhaseTask, levels: usize) -> Grid<'a> {
        let m = links.elements();
        let step = std::f64::consts::TAU / levels as f64;
        let mut h_ru = vec![Complex64::new(0.0, 0.0); m];
        links.irs_uav(&task.position, &mut h_ru);
        let sources: Vec<(Source, f64)> = std::iter::once((Source::Device(task.device), 1.0))
            .chain(
                links
                    .jammer_sources()
                    .zip(links.jammer_power_w.iter().map(|p| p.sqrt())),
            )
            .collect();
        let zero = Complex64::new(0.0, 0.0);
        let mut x = vec![[zero; 1 + MAX_JAMMERS]; m];
        let mut c = [zero; 1 + MAX_JAMMERS];
        let mut cascade = vec![zero; m];
        for (a, &(source, scale)) in sources.iter().enumerate() {
            c[a] = links.direct(source, &task.position) * scale;
            links.cascade(source, &h_ru, &mut cascade);
            for (x, z) in x.iter_mut().zip(&cascade) {
                x[a] = z * scale;
            }
        }
        Grid {
            links,
            x,
            c,
            unit: if levels == LEVELS && links.levels.len() == LEVELS {
                links.levels.clone()
            } else {
                (0..levels)
                    .map(|l| links.amplitude.reflect(l as f64 * step))
                    .collect()
            },
        }
    }
}

/// The phases of `task` on the 2^`bits` grid θ = 2π l / 2^b. `phases` (continuous, e.g. the
/// MM result) are rounded to the nearest level, after each of [`ROTATIONS`] common rotations
/// across one level (a common rotation leaves the SINR unchanged but not the rounding), then
/// refined: each element in turn takes the level that maximizes the SINR with the others
/// held (found in O(1), `Grid::best_level`), sweeps repeating until one changes nothing; on small problems
/// ([`PAIR_BUDGET`]) the best joint change of two elements follows, and the sweeps again,
/// until neither helps. A change is made only if it raises the SINR, so the result is never
/// below the rounded phases. The best rotation's result is returned. O(M) per sweep.
pub fn quantize(links: &Links, task: &PhaseTask, phases: &[f64], bits: u32) -> PhaseOutcome {
    let m = links.elements();
    let levels = 1usize << bits;
    let step = std::f64::consts::TAU / levels as f64;
    let grid = Grid::of(links, task, levels);
    let pairs = m * m.saturating_sub(1) / 2 * levels * levels <= PAIR_BUDGET;
    let refine = |offset: f64| {
        let mut level: Vec<usize> = (0..m)
            .map(|i| {
                let theta = phases.get(i).copied().unwrap_or(0.0) + offset;
                (theta / step).round().rem_euclid(levels as f64) as usize % levels
            })
            .collect();
        grid.single_sweeps(&mut level);
        while pairs && grid.best_pair(&mut level) {
            grid.single_sweeps(&mut level);
        }
        (grid.ratio(&grid.sums(&level)), level)
    };
    let (ratio, level) = (0..ROTATIONS)
        .map(|r| refine(step * r as f64 / ROTATIONS as f64))
        .fold((f64::NEG_INFINITY, Vec::new()), |a, b| {
            if b.0 > a.0 { b } else { a }
        });
    PhaseOutcome {
        phases: level.iter().map(|&l| l as f64 * step).collect(),
        ratio,
        iterations: 0,
    }
}

/// Most sweeps of [`sweep_practical`].
pub const MAX_PRACTICAL_SWEEPS: u32 = 50;

/// The phase step of `task` under the practical law: element-wise ascent on the exact SINR
/// over the law's [`LEVELS`] levels, from the task's phases (rounded to the levels) or, with
/// none, from co-phasing every cascade with the direct link. Each element in turn takes its
/// best level with the others held: in the first sweep by a scan of the levels
/// (`Grid::scanned_level`), then by a climb from its level (`Grid::climbed_level`) while the
/// sweeps raise the SINR by more than `tolerance` of it, then by a scan again; it stops when
/// a scanning sweep gains no more than that, or after [`MAX_PRACTICAL_SWEEPS`]. Each change
/// raises the SINR. On the host in f64, whatever the backend; `iterations` counts sweeps.
/// (Against the backends' element-wise MM: on the presets' slots at or above its SINR after
/// 2 000 iterations, and at M = 2 400 a full solve in a ninth of plain MM's time, since a
/// sweep costs about one MM step and MM's steps shrink as λ grows with M.)
pub fn sweep_practical(links: &Links, task: &PhaseTask, tolerance: f64) -> PhaseOutcome {
    let m = links.elements();
    let step = std::f64::consts::TAU / LEVELS as f64;
    let grid = Grid::of(links, task, LEVELS);
    let start = |i: usize| match task.init.get(i) {
        Some(&theta) if task.init.len() == m => theta,
        _ => grid.c[0].arg() - grid.x[i][0].arg(),
    };
    let mut level: Vec<usize> = (0..m)
        .map(|i| (start(i) / step).round().rem_euclid(LEVELS as f64) as usize % LEVELS)
        .collect();
    let mut ratio = grid.ratio(&grid.sums(&level));
    let (mut sweeps, mut scan) = (0, true);
    while sweeps < MAX_PRACTICAL_SWEEPS {
        sweeps += 1;
        let mut s = grid.sums(&level);
        for i in 0..m {
            let l = if scan {
                grid.scanned_level(&s, &level, i)
            } else {
                grid.climbed_level(&s, &level, i)
            };
            if l != level[i] {
                s = grid.with(&s, &level, i, l);
                level[i] = l;
            }
        }
        let next = grid.ratio(&grid.sums(&level));
        let gain = next - ratio;
        ratio = ratio.max(next);
        // A NaN gain (a degenerate slot) settles too.
        let settled = gain.partial_cmp(&(tolerance * ratio)) != Some(std::cmp::Ordering::Greater);
        // Climbs settled: one scanning sweep more, which moves an element to a better
        // level anywhere on the circle; if it moves none enough, stop.
        match (settled, scan) {
            (true, true) => break,
            (true, false) => scan = true,
            (false, _) => scan = false,
        }
    }
    PhaseOutcome {
        phases: level.iter().map(|&l| l as f64 * step).collect(),
        ratio,
        iterations: sweeps,
    }
}

/// Whether `settings` under `links` take [`sweep_practical`]: the practical law with `auto`
/// (or `family`, which moves unit-modulus phases only). `plain` and `adaptive` run the
/// backend's element-wise MM.
fn practical_sweeps(links: &Links, settings: &PhaseSettings) -> bool {
    !links.amplitude.is_ideal() && links.elements() > 0 && settings.method.needs_unit_modulus()
}

/// The phases of `tasks`: the backend's phase kernel, or under the practical law with `auto`
/// the element sweeps [`sweep_practical`]; with b-bit phase shifters, then [`quantize`] of
/// each result (the sweeps and the quantization on the host, in f64, whatever the backend).
pub fn solve_tasks(
    kernels: &dyn Kernels,
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    solve_tasks_from(kernels, links, tasks, settings, false)
}

/// [`solve_tasks`], with `better` each task started from the better of its `init` and
/// co-phasing ([`better_starts`], chosen inside the backend's solve where it can).
fn solve_tasks_from(
    kernels: &dyn Kernels,
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
    better: bool,
) -> Result<Vec<PhaseOutcome>> {
    let out = if practical_sweeps(links, settings) {
        let tasks: std::borrow::Cow<[PhaseTask]> = if better {
            let mut chosen = tasks.to_vec();
            better_starts(links, &mut chosen);
            chosen.into()
        } else {
            tasks.into()
        };
        tasks
            .par_iter()
            .map(|t| sweep_practical(links, t, settings.tolerance))
            .collect()
    } else if better {
        kernels.phase_mm_from_better(links, tasks, settings)?
    } else {
        kernels.phase_mm(links, tasks, settings)?
    };
    let bits = links.phase_bits.filter(|_| links.elements() > 0);
    let Some(bits) = bits else {
        return Ok(out);
    };
    Ok(tasks
        .par_iter()
        .zip(out.into_par_iter())
        .map(|(task, o)| PhaseOutcome {
            iterations: o.iterations,
            ..quantize(links, task, &o.phases, bits)
        })
        .collect())
}

/// Optimizes the phases of every slot for `devices[n]` at `positions[n]`, starting from
/// `init[n]` (empty: co-phasing).
pub fn optimize(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    devices: &[usize],
    init: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    solve_tasks(
        kernels,
        links,
        &tasks_of(positions, devices, init),
        settings,
    )
}

/// One task per slot: `devices[n]` at `positions[n]`, started from `init[n]`.
fn tasks_of(positions: &[[f64; 3]], devices: &[usize], init: &[Vec<f64>]) -> Vec<PhaseTask> {
    positions
        .iter()
        .zip(devices)
        .zip(init)
        .map(|((q, &k), theta)| PhaseTask {
            position: *q,
            device: k,
            init: theta.clone(),
        })
        .collect()
}

pub use crate::backend::cpu::phase::better_starts;

/// The phases of a proposed trajectory (an SCA step, a waypoint move), per slot. With a
/// method that has a slow tail (plain and adaptive MM,
/// [`PhaseMethod::has_slow_tail`](crate::backend::PhaseMethod::has_slow_tail)),
/// [`optimize`] twice, from `init` and from co-phasing, keeping per slot the better: after
/// the UAV moves, the old phases can start the iteration on a slow tail that a fresh start
/// avoids, and a move's gain is judged on its slots' best phases. With `auto` and the
/// family search, from co-phasing alone: on the presets at M = 150, 600 and 2 400 the warm
/// start's result was never above the fresh one's by more than 1.8e-6 of the slot's SINR,
/// while the fresh start was above the warm one's by up to 2e-3 at M ≥ 600 (MM from the
/// warm start stops below it), so the warm solve only costs time. Kernels of f32 precision
/// ([`Precision::F32`](crate::backend::Precision), the GPU's) keep both starts with every
/// method: their MM from co-phasing hands the family search phases a little below the warm
/// ones, and a large array's trajectory proposals were then all refused (docs/model.md,
/// "the proposals' starts"). Solving once from the start of higher SINR was tried first:
/// the SCA steps were then refused on large arrays.
pub fn optimize_proposed(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    devices: &[usize],
    init: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    let fresh = vec![Vec::new(); positions.len()];
    let cold = optimize(kernels, links, positions, devices, &fresh, settings)?;
    let both_starts = kernels.profile().precision == crate::backend::Precision::F32;
    if !settings.method.has_slow_tail() && !both_starts {
        return Ok(cold);
    }
    let warm = optimize(kernels, links, positions, devices, init, settings)?;
    Ok(warm
        .into_iter()
        .zip(cold)
        .map(|(w, c)| if c.ratio > w.ratio { c } else { w })
        .collect())
}

/// Phases and SINR per watt of `devices[i]` at `positions[i]`: with `settings`,
/// [`optimize_proposed`] from `init[i]`; without (fixed phases), or with no IRS, the
/// phases `init[i]` kept and the ratio they give.
pub fn optimized_or_fixed(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    devices: &[usize],
    init: &[Vec<f64>],
    settings: Option<&PhaseSettings>,
) -> Result<Vec<(Vec<f64>, f64)>> {
    if let Some(settings) = settings.filter(|_| links.elements() > 0) {
        let out = optimize_proposed(kernels, links, positions, devices, init, settings)?;
        return Ok(out.into_iter().map(|o| (o.phases, o.ratio)).collect());
    }
    let gains = kernels.channel_gains(links, positions, init)?;
    Ok((0..positions.len())
        .map(|i| {
            let r = gains.sinr(links, 1.0, devices[i], i);
            (init[i].clone(), r)
        })
        .collect())
}

/// The scheduling block's phase tasks for device `devices[n]` in each slot n: from the
/// slot's current phases if that is the device it serves now, else from that device's
/// phases of the last scheduling block (`previous[k][n]`, when kept), else from co-phasing.
fn device_tasks(
    positions: &[[f64; 3]],
    devices: &[usize],
    current: &[usize],
    current_phases: &[Vec<f64>],
    previous: &[Vec<Vec<f64>>],
) -> Vec<PhaseTask> {
    positions
        .iter()
        .enumerate()
        .map(|(i, q)| PhaseTask {
            position: *q,
            device: devices[i],
            init: if current[i] == devices[i] {
                current_phases[i].clone()
            } else {
                previous
                    .get(devices[i])
                    .and_then(|d| d.get(i))
                    .cloned()
                    .unwrap_or_default()
            },
        })
        .collect()
}

/// The phases optimized for every device in every slot: `result[k][n]`. This is what the
/// scheduling block judges each candidate with (K small problems per slot), each started
/// from the slot's current phases if it serves that device, else from that device's phases of
/// the last block (`previous`, its `result`, or empty) where those start higher than
/// co-phasing, else from co-phasing.
pub fn optimize_all_devices(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    current: &[usize],
    current_phases: &[Vec<f64>],
    previous: &[Vec<Vec<f64>>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<PhaseOutcome>>> {
    let k = links.devices.len();
    let n = positions.len();
    let tasks: Vec<PhaseTask> = (0..k)
        .flat_map(|dev| device_tasks(positions, &vec![dev; n], current, current_phases, previous))
        .collect();
    let better = !previous.is_empty();
    let mut out = solve_tasks_from(kernels, links, &tasks, settings, better)?.into_iter();
    Ok((0..k).map(|_| out.by_ref().take(n).collect()).collect())
}

/// The ratios of [`optimize_all_devices`] without keeping its K·N·M phases: one device at
/// a time, so at most N·M phases exist at once. `result[k][n]`.
pub fn all_device_ratios(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    current: &[usize],
    current_phases: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<f64>>> {
    let n = positions.len();
    (0..links.devices.len())
        .map(|dev| {
            let tasks = device_tasks(positions, &vec![dev; n], current, current_phases, &[]);
            Ok(solve_tasks(kernels, links, &tasks, settings)?
                .into_iter()
                .map(|o| o.ratio)
                .collect())
        })
        .collect()
}

/// The phases [`optimize_all_devices`] gives `chosen[n]` in every slot, recomputed for the
/// chosen device alone: the same tasks, so the same phases (the kernels are deterministic).
pub fn chosen_device_phases(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    chosen: &[usize],
    current: &[usize],
    current_phases: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<f64>>> {
    let tasks = device_tasks(positions, chosen, current, current_phases, &[]);
    Ok(solve_tasks(kernels, links, &tasks, settings)?
        .into_iter()
        .map(|o| o.phases)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn best_level_equals_a_scan_of_every_level() {
        // The closed-form neighbour of the stationary points against all 2^b levels, on
        // random sums and cascades over six decades, b = 1..8. Planted bug (only the lower
        // neighbour of each stationary point): fails.
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(4);
        let scenario = crate::Scenario::preset("paper-b").unwrap();
        let links = Links::new(&scenario);
        let mut c = |scale: f64| {
            Complex64::from_polar(
                scale * 10f64.powf(rng.gen_range(-3.0..3.0)),
                rng.gen_range(0.0..std::f64::consts::TAU),
            )
        };
        for bits in 1..=8u32 {
            let levels = 1usize << bits;
            let step = std::f64::consts::TAU / levels as f64;
            for trial in 0..500 {
                let m = 3;
                // One to MAX_JAMMERS jammers; the unused lanes stay zero.
                let jammers = 1 + trial % MAX_JAMMERS;
                let mut sums = || -> Sums {
                    std::array::from_fn(|a| {
                        if a <= jammers {
                            c(1e-6)
                        } else {
                            Complex64::new(0.0, 0.0)
                        }
                    })
                };
                let grid = Grid {
                    links: &links,
                    x: (0..m).map(|_| sums()).collect(),
                    c: sums(),
                    unit: (0..levels)
                        .map(|l| Complex64::from_polar(1.0, l as f64 * step))
                        .collect(),
                };
                let level: Vec<usize> = (0..m).map(|i| (i * 7 + bits as usize) % levels).collect();
                let s = grid.sums(&level);
                let ours = grid.best_level(&s, &level, 1);
                let value = |l: usize| grid.ratio(&grid.with(&s, &level, 1, l));
                let best = (0..levels).map(value).fold(f64::NEG_INFINITY, f64::max);
                // Ties and rounding: the chosen level's SINR equals the best to 1e-12.
                assert!(value(ours) >= best * (1.0 - 1e-12), "b = {bits}");
            }
        }
    }
}
