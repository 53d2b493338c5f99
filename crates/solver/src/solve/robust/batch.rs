//! The robust phase step on a backend's kernels: the weighted MM of [`slot`](super::slot)
//! for a batch of slots at once, the S jammer sets in one call. Per step the kernels form
//! every term's channel ([`Kernels::channels`]: the device and the S·J jammers of the
//! draws, stacked as the sources of one [`Links`]) and the minorizer's weighted cascades
//! ([`Kernels::weighted_cascades`]), the O(M (1 + S J)) parts of the step; the host keeps
//! the O(M) rest (the element update, the curvature's trial and error) in f64. On a GPU
//! the two calls run in f32, and the exact f64 score of the design decides whether a block's
//! result is kept (`State::offer`), as for every robust step.
//!
//! The curvature bound is [`slot`](super::slot)'s with `max_i |h_ru[i]|²` taken from the
//! geometry (√ρ / D times the array's amplitude bound), so that the host never forms the
//! M-element channels; it is no tighter, so each step is still a minorize–maximize step.

use num_complex::Complex64;

use super::slot::{PhaseSet, PhaseSteps, gershgorin, weighted_point};
use crate::backend::Kernels;
use crate::error::Result;
use crate::geometry::distance;
use crate::model::Links;
use crate::model::channel::Source;
use crate::scenario::Scenario;

/// The first curvature tried, as a fraction of the safe bound (as in `slot`).
const FIRST_CURVATURE_SCALE: f64 = 1.0 / 64.0;

/// The training draws as one set of links for the kernels: the devices, then jammer j of
/// draw s as jammer s J + j.
pub struct StackedDraws {
    links: Links,
    /// `|h_t^H h_t'|` of the draws' jammer–IRS responses ([`super::slot::jammer_gram`]).
    gram: Vec<Vec<f64>>,
    /// ‖h_xr‖² of each source.
    norm_sq: Vec<f64>,
    jammers: usize,
    draws: usize,
    set: PhaseSet<'static>,
}

/// One slot of a batch: the UAV's position, the device served at `power_w`, and the start
/// (empty: co-phase the device's reflected paths with its direct link).
pub struct BatchTask {
    /// The UAV's position, in m.
    pub position: [f64; 3],
    /// The device served.
    pub device: usize,
    /// Its transmit power, in W.
    pub power_w: f64,
    /// The starting phases (M of them), or none.
    pub start: Vec<f64>,
}

/// A task's result: its phases, weighted rate (bit/s/Hz) and SINR per watt in each draw.
pub struct BatchResult {
    /// The phases found, in rad.
    pub phases: Vec<f64>,
    /// Their weighted rate Σ_s μ_s log2(1 + p r_s), in bit/s/Hz.
    pub rate: f64,
    /// r_s, the SINR per watt in each draw.
    pub ratios: Vec<f64>,
}

/// One MM iterate: the coefficients, their levels (none on the circle), the phases, every
/// term's channel (t = 0 the device, t = 1 + s J + j the jammers) and the weighted rate.
#[derive(Clone)]
struct Point {
    u: Vec<Complex64>,
    level: Vec<usize>,
    theta: Vec<f64>,
    h: Vec<Complex64>,
    interference: Vec<f64>,
    signal: f64,
    value: f64,
}

impl StackedDraws {
    /// The draws `positions[s][j]` of `scenario`'s jammers, stacked, with their `gram`.
    pub fn new(scenario: &Scenario, positions: &[Vec<[f64; 3]>], gram: &[Vec<f64>]) -> Self {
        let assumed = scenario.jammer_list();
        let jammers: Vec<_> = positions
            .iter()
            .flat_map(|p| {
                assumed
                    .iter()
                    .zip(p)
                    .map(|(j, &position)| crate::scenario::Jammer { position, ..*j })
            })
            .collect();
        let links = Links::new(&scenario.with_jammers(jammers));
        let k = links.devices.len();
        let norm_sq = (0..k)
            .map(Source::Device)
            .chain(links.jammer_sources())
            .map(|x| links.source_irs(x).iter().map(|z| z.norm_sqr()).sum())
            .collect();
        StackedDraws {
            set: PhaseSet::of(&links).into_owned(),
            gram: gram.to_vec(),
            norm_sq,
            jammers: assumed.len(),
            draws: positions.len(),
            links,
        }
    }

    /// Whether the kernels can run this set's phase step: the circle and the practical law's
    /// levels. The 2^b grid's element sweeps need every element's cascade, so they stay on
    /// the host (`slot`).
    pub fn on_kernels(&self) -> bool {
        !matches!(self.set, PhaseSet::Levels { grid: true, .. })
    }

    fn devices(&self) -> usize {
        self.links.devices.len()
    }

    /// The point of `u` for each task from one [`Kernels::channels`] call.
    fn points(
        &self,
        kernels: &dyn Kernels,
        tasks: &[&BatchTask],
        weights: &[f64],
        iterates: Vec<(Vec<Complex64>, Vec<usize>)>,
    ) -> Result<Vec<Point>> {
        let positions: Vec<[f64; 3]> = tasks.iter().map(|t| t.position).collect();
        let theta: Vec<Vec<f64>> = iterates
            .iter()
            .map(|(u, level)| self.set.phases(u, level))
            .collect();
        let h = kernels.channels(&self.links, &positions, &theta)?;
        let (k, j) = (self.devices(), self.jammers);
        let power = &self.links.jammer_power_w;
        Ok(iterates
            .into_iter()
            .zip(theta)
            .zip(h)
            .zip(tasks)
            .map(|((((u, level), theta), h), task)| {
                let mut terms = Vec::with_capacity(1 + self.draws * j);
                terms.push(h[task.device]);
                terms.extend_from_slice(&h[k..]);
                // Every draw's jammers have the scenario's powers: the first J.
                let (signal, interference, value) =
                    weighted_point(&terms, task.power_w, &power[..j], &self.links, weights);
                Point {
                    u,
                    level,
                    theta,
                    h: terms,
                    interference,
                    signal,
                    value,
                }
            })
            .collect())
    }

    /// The starts: each task's phases on the set, or co-phasing (from the device's cascade,
    /// one [`Kernels::weighted_cascades`] call for the tasks without a start).
    fn starts(
        &self,
        kernels: &dyn Kernels,
        tasks: &[&BatchTask],
    ) -> Result<Vec<(Vec<Complex64>, Vec<usize>)>> {
        let m = self.links.elements();
        let sources = self.devices() + self.links.jammer_count();
        let cold: Vec<usize> = (0..tasks.len())
            .filter(|&i| tasks[i].start.len() != m)
            .collect();
        let weights: Vec<Vec<Complex64>> = cold
            .iter()
            .map(|&i| {
                let mut w = vec![Complex64::new(0.0, 0.0); sources];
                w[tasks[i].device] = Complex64::new(1.0, 0.0);
                w
            })
            .collect();
        let positions: Vec<[f64; 3]> = cold.iter().map(|&i| tasks[i].position).collect();
        let cascades = kernels.weighted_cascades(&self.links, &positions, &weights)?;
        let mut co_phased = cold.iter().zip(cascades);
        let mut next = co_phased.next();
        Ok((0..tasks.len())
            .map(|i| {
                let task = tasks[i];
                let theta = match &next {
                    Some((c, b)) if **c == i => {
                        let d = self
                            .links
                            .direct(Source::Device(task.device), &task.position)
                            .arg();
                        let theta = b
                            .iter()
                            .map(|b| (d - b.arg()).rem_euclid(std::f64::consts::TAU))
                            .collect();
                        next = co_phased.next();
                        theta
                    }
                    _ => task.start.clone(),
                };
                self.set.start(&theta)
            })
            .collect())
    }

    /// The safe curvature of a task's step (`slot::curvature` with max_i |h_ru[i]|² bounded
    /// by the geometry).
    fn curvature(&self, task: &BatchTask, q: &[f64]) -> f64 {
        let irs = &self.links.irs;
        let d = distance(&task.position, &irs.position);
        let max_ru = (self.links.ref_gain.sqrt() / d * irs.amplitude_bound(&task.position)).powi(2);
        let k = self.devices();
        let n0 = self.norm_sq[task.device];
        let trace: f64 = q[0] * n0
            + q[1..]
                .iter()
                .zip(&self.norm_sq[k..])
                .map(|(q, n)| q * n)
                .sum::<f64>();
        max_ru * trace.min(q[0] * n0 + gershgorin(&q[1..], &self.gram))
    }

    /// The minorizer's weights at `now` (`slot`'s `q` and coefficients), as weights over
    /// the stacked sources for [`Kernels::weighted_cascades`].
    fn minorizer(
        &self,
        task: &BatchTask,
        weights: &[f64],
        now: &Point,
    ) -> (Vec<f64>, Vec<Complex64>) {
        let j = self.jammers;
        let t_count = 1 + self.draws * j;
        let power = &self.links.jammer_power_w;
        let mut q = vec![0.0; t_count];
        let mut coef = vec![Complex64::new(0.0, 0.0); t_count];
        let mut device = 0.0;
        for s in 0..self.draws {
            let i0 = now.interference[s];
            let w = now.signal / (i0 * (i0 + now.signal));
            device += weights[s] / (i0 + now.signal);
            q[0] += weights[s] * w * task.power_w;
            for jj in 0..j {
                let t = 1 + s * j + jj;
                q[t] = weights[s] * w * power[s * j + jj];
                coef[t] = -(weights[s] * w * power[s * j + jj]) * now.h[t].conj();
            }
        }
        coef[0] = task.power_w * device * now.h[0].conj();
        let k = self.devices();
        let mut stacked = vec![Complex64::new(0.0, 0.0); k + self.draws * j];
        stacked[task.device] = coef[0];
        stacked[k..].copy_from_slice(&coef[1..]);
        (q, stacked)
    }

    /// The weighted MM of `slot::optimize_phases` for every task at once, with the draws'
    /// `weights`: each task's phases, weighted rate and per-draw ratios.
    pub fn optimize(
        &self,
        kernels: &dyn Kernels,
        tasks: &[BatchTask],
        weights: &[f64],
        steps: PhaseSteps,
    ) -> Result<Vec<BatchResult>> {
        let all: Vec<&BatchTask> = tasks.iter().collect();
        let mut now = self.points(kernels, &all, weights, self.starts(kernels, &all)?)?;
        let m = self.links.elements();
        let mut scale = vec![FIRST_CURVATURE_SCALE; tasks.len()];
        let mut active: Vec<usize> = (0..tasks.len())
            .filter(|&i| m > 0 && tasks[i].power_w > 0.0)
            .collect();
        for _ in 0..steps.max_steps {
            if active.is_empty() {
                break;
            }
            let (curvature, stacked): (Vec<f64>, Vec<Vec<Complex64>>) = active
                .iter()
                .map(|&i| {
                    let (q, w) = self.minorizer(&tasks[i], weights, &now[i]);
                    (self.curvature(&tasks[i], &q), w)
                })
                .unzip();
            let positions: Vec<[f64; 3]> = active.iter().map(|&i| tasks[i].position).collect();
            let linear = kernels.weighted_cascades(&self.links, &positions, &stacked)?;
            // The curvature's trial and error, all pending tasks per kernel call.
            let mut next: Vec<Option<Point>> = vec![None; active.len()];
            let mut pending: Vec<usize> = (0..active.len()).collect();
            while !pending.is_empty() {
                let iterates = pending
                    .iter()
                    .map(|&a| {
                        let i = active[a];
                        let lambda = scale[i] * curvature[a];
                        let p = &now[i];
                        (0..m)
                            .map(|e| {
                                let kept = p.level.get(e).copied().unwrap_or(0);
                                self.set.element(linear[a][e], lambda, p.u[e], kept)
                            })
                            .unzip()
                    })
                    .collect();
                let picked: Vec<&BatchTask> = pending.iter().map(|&a| &tasks[active[a]]).collect();
                let tried = self.points(kernels, &picked, weights, iterates)?;
                let mut still = Vec::new();
                for (&a, point) in pending.iter().zip(tried) {
                    let i = active[a];
                    if point.value >= now[i].value || scale[i] >= 1.0 {
                        next[a] = Some(point);
                    } else {
                        scale[i] = (scale[i] * 4.0).min(1.0);
                        still.push(a);
                    }
                }
                pending = still;
            }
            let mut going = Vec::new();
            for (a, point) in next.into_iter().enumerate() {
                let i = active[a];
                let point = point.expect("every pending task ends with a point");
                if point.value.is_nan() || point.value < now[i].value {
                    continue; // rounding at the safe curvature: keep the better point
                }
                let gain = point.value - now[i].value;
                now[i] = point;
                scale[i] = (scale[i] * 0.5).max(1e-6);
                if gain > steps.tolerance * now[i].value.abs() {
                    going.push(i);
                }
            }
            active = going;
        }
        Ok(now
            .into_iter()
            .zip(tasks)
            .map(|(p, task)| BatchResult {
                ratios: p
                    .interference
                    .iter()
                    .map(|i| p.h[0].norm_sqr() / i)
                    .collect(),
                rate: p.value,
                phases: if p.theta.len() == m {
                    p.theta
                } else {
                    task.start.clone()
                },
            })
            .collect())
    }
}
