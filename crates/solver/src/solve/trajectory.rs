//! Trajectory block: the paper's SCA construction with Dinkelbach on the EE ratio, each
//! convex sub-problem solved by clarabel, inside a trust region.
//!
//! # The surrogate, re-derived
//! Phase terms are frozen at the expansion point q0 (the paper's H_k, H_j): in slot n the
//! served device's gain is g_k = |c1 δ1 + c2 δ2|² = δᵀA_kδ with δ = (1/d_ku, 1/d_ru),
//! c1 = √ρ e^{−j2πd_ku0/λ}, c2 = d_ru0 · h_krᴴΓh_ru(q0), A_k = Re(c cᴴ) (2 × 2, PSD); the
//! jammer's gain is δ_jᵀA_jδ_j likewise. With S, G as in the paper,
//! R = log2(1 + 1/(SG)), p g_k ≥ 1/S, Σ_j p_j g_j + σ² ≤ G, and:
//!
//! * **Lemma 1.** log2(1 + 1/(SG)) is jointly convex for S, G > 0 (its Hessian is positive
//!   definite), so its tangent at (S0, G0) is a global lower bound. The printed slopes
//!   ζ = −log2(e/(S0 + S0²G0)) are a slip: the derivative is ζ1 = −log2(e)/(S0 + S0²G0)
//!   (and ζ2 likewise). In the scaled variables s = S/S0, γ = G/G0 both slopes equal
//!   −log2(e)·Γ0/(1 + Γ0), Γ0 the SINR at q0.
//! * **Signal (C1).** δᵀA_kδ is convex in δ, so p g_k ≥ p(f0 + w·(δ − δ0)), w = 2A_kδ0,
//!   a global bound. The paper then uses lower slacks ξ ≤ 1/d for both links, which is valid
//!   only when both slopes w_i are positive (cascade and direct link in phase). Here each
//!   slack's direction follows the sign of its slope: w_i > 0 takes ξ_i ≤ 1/d_i (the paper's
//!   ξ1, ξ2: F ≤ ξ^{−2}, with ξ^{−2} replaced by its tangent, a lower bound since ξ^{−2} is
//!   convex; the printed "F − ξ̃^{−2}" should read "F − ξ̃"), w_i < 0 takes ξ_i ≥ 1/d_i.
//! * **Jamming (C2).** The paper upper-bounds g_j by the same quadratic form in upper slacks
//!   ξ3, ξ4 ≥ 1/d, which holds only if g_j is increasing in both, false whenever the IRS
//!   cancels part of the jamming (the case it is there for). Here the expansion is exact:
//!   g_j(δ) = f_j0 + w_j·(δ − δ0) + (δ − δ0)ᵀA_j(δ − δ0), and the last term is at most
//!   λ_max(A_j) Σ_i ‖q − q0‖²/(d_i,min d_i0)², since |1/d − 1/d0| ≤ ‖q − q0‖/(d d0) and the
//!   trust region keeps d ≥ d_i,min. The linear term takes sign-directed slacks as above
//!   (ξ ≥ 1/d: ξ^{−2} ≤ F̃, F̃ the tangent of the convex F, a lower bound).
//! * **Energy.** ϑ1 follows the erratum in docs/model.md; e ≥ ϑ1^{1/2} is equivalent to
//!   1/e² ≤ e² + v²/v0², whose right side is replaced by its tangent L0. The speed enters through v̂ ≥ ‖Δq‖/Δt (tight, since the v² and v³ terms grow with
//!   v) and ŵ ≥ v̂³; all cones are second-order cones. The induced term uses ‖Δq‖ directly, as it falls with v.
//!
//! Every bound is tight at the expansion point, so the point is feasible and the surrogate EE
//! there equals the exact EE; the surrogate never exceeds the frozen-phase EE. Because the
//! frozen phases drift as the UAV moves (λ = 0.2 m), the driver accepts a proposal only if
//! the exact EE, with phases re-optimized, does not fall, and shrinks the trust region if not.
//!
//! # The exact slope
//! The two-term model keeps each path's phase of q0, but every path's phase turns as
//! e^{−j2πd/λ} when the UAV moves, so the model's slope is not the EE's. The EE the driver
//! accepts has its phases re-optimized, V(q) = max_θ EE(q, θ), and by the envelope theorem
//! ∇V(q0) is the slope of EE(q, θ*) with the phases held, turning included. A step of the
//! bound model alone therefore converges where the model's slope vanishes, not V's, and the
//! last part of the climb crawls in steps of millimetres. With `exact_slope`, each slot's
//! throughput is instead its first-order model R0 + ∇R·(q − q0) in the horizontal plane,
//! ∇R taken from the exact channel's gains (the served device's and every jammer's, far or
//! near field, the amplitude law included; central differences, ε = λ/1000, relative error
//! about (2πε/λ)² = 4e-5), so the surrogate's slope is the exact one. The energy keeps its
//! convex bound. The slacks and the s, γ cones of the bound model are left out there: what
//! they add over the linear term is second order in 1/d, of order (step/d)², far below the
//! phase turning's (2π·step/λ)² that no convex model holds. That surrogate is no longer a
//! bound: the driver's exact check and its trust region, updated from the ratio of the gain
//! to the predicted one, keep its steps where it holds. It has about half the cones of the
//! bound model.
//!
//! # Solving the sub-problems
//! Without demands, either model's only coupling runs along the chain of waypoints: there
//! [`super::chain`] solves it in O(N) per Newton step, its auxiliary variables eliminated.
//! Elsewhere, and as the tests' oracle, clarabel solves the conic form built here.

use clarabel::solver::SupportedConeT;
use num_complex::Complex64;
use rayon::prelude::*;

use super::chain::{ChainProblem, Segment, Slack, SlotRate};
use super::conic::{Affine, ConicProblem};
use crate::error::Result;
use crate::geometry::distance;
use crate::model::channel::Source;
use crate::model::link::interference;
use crate::model::{Design, Links, propulsion};
use crate::scenario::Scenario;

/// Dinkelbach iterations per proposal, and its stopping tolerance relative to the throughput
/// (the `dinkelbach` table of the solve settings).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DinkelbachSettings {
    /// Dinkelbach steps (conic solves) per trajectory proposal (default 1; must be ≥ 1).
    pub max_iterations: usize,
    /// Stop once the surrogate gap R̃ − λẼ is at most this fraction of the current
    /// throughput (default 1e-5).
    pub tolerance: f64,
    /// Solve the sub-problem on its chain structure ([`super::chain`]) where it applies (no
    /// demands, no segment at the speed limit at the expansion point), the conic form by
    /// clarabel elsewhere (default true; false always solves the conic form, the oracle the
    /// tests compare the chain solver with).
    pub chain: bool,
}

impl Default for DinkelbachSettings {
    fn default() -> Self {
        DinkelbachSettings {
            max_iterations: 1,
            tolerance: 1e-5,
            chain: true,
        }
    }
}

/// A proposed trajectory and what the surrogate predicts for it.
#[derive(Clone, Debug)]
pub struct Proposal {
    /// The N+1 proposed waypoints in m, endpoints fixed, at the altitude.
    pub trajectory: Vec<[f64; 3]>,
    /// The surrogate's EE R̃/Ẽ at the proposal, in bit/J (frozen phases; not the exact EE).
    pub surrogate_ee: f64,
    /// The surrogate's throughput R̃ at the proposal, in bits.
    pub surrogate_bits: f64,
    /// The surrogate's energy Ẽ at the proposal, in J.
    pub surrogate_energy_j: f64,
    /// Dinkelbach steps (convex solves) that were run.
    pub dinkelbach_iterations: usize,
    /// Whether the chain solver ([`super::chain`]) solved every one of them (else clarabel
    /// solved the conic form, in some or all).
    pub by_chain: bool,
}

/// Whether a slack bounds 1/d from below (ξ ≤ 1/d) or from above (ξ ≥ 1/d).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Below,
    Above,
}

/// One link of the frozen model: the node the UAV links to and the distance at q0.
struct Link {
    node: [f64; 3],
    d0: f64,
}

/// The frozen two-term model |c1/d1 + c2/d2|² of one slot and source.
struct Frozen {
    links: [Link; 2],
    a: [[f64; 2]; 2],
}

/// What slot n's rate bound needs from the channel at the current design, computed for every
/// slot in parallel before the bounds are built in order: the served device `k`, its gain
/// and each jammer's at frozen phases (with p_j / σ²), g0 = 1 + Σ_j p_j g_j / σ², the SINR,
/// and with the exact slope the rate's gradient in the horizontal plane (bit/s/Hz per m).
struct SlotChannel {
    k: usize,
    signal: Frozen,
    jams: Vec<(Frozen, f64)>,
    g0: f64,
    sinr0: f64,
    slope: Option<[f64; 2]>,
}

impl SlotChannel {
    /// Slot n's channel (waypoint n, slot n − 1), or None where the slot sends nothing
    /// (no power or no gain), which then has no rate term.
    fn at(links: &Links, design: &Design, n: usize, exact_slope: bool) -> Option<SlotChannel> {
        let slot = n - 1;
        let k = design.schedule[slot];
        let p = design.power_w[k][slot];
        let q = &design.trajectory[n];
        let mut h_ru = vec![Complex64::new(0.0, 0.0); links.elements()];
        links.irs_uav(q, &mut h_ru);
        let reflections = links.reflections(&design.irs_phases_rad[slot]);
        let signal = Frozen::new(links, Source::Device(k), q, &h_ru, &reflections);
        let f0 = signal.value();
        if p <= 0.0 || f0 <= 0.0 {
            return None;
        }
        let jams: Vec<(Frozen, f64)> = links
            .jammer_sources()
            .zip(&links.jammer_power_w)
            .map(|(j, &power)| {
                (
                    Frozen::new(links, j, q, &h_ru, &reflections),
                    power / links.noise_floor_w(),
                )
            })
            .collect();
        let g0 = interference(jams.iter().map(|(f, pj)| pj * f.value()).sum::<f64>(), 1.0);
        let sinr0 = p * f0 / links.noise_floor_w() / g0;
        let slope = (exact_slope && links.elements() > 0).then(|| {
            let shifted = Shifted::new(links, q);
            let pj = jams.iter().map(|(_, pj)| *pj);
            rate_slope(links, k, f0, g0, sinr0, pj, &reflections, &shifted)
        });
        Some(SlotChannel {
            k,
            signal,
            jams,
            g0,
            sinr0,
            slope,
        })
    }
}

/// h_ru at q0 ± ε along x and y: `[axis][0]` is +ε, `[axis][1]` is −ε.
struct Shifted {
    eps: f64,
    h_ru: [[Vec<Complex64>; 2]; 2],
    at: [[[f64; 3]; 2]; 2],
}

impl Shifted {
    fn new(links: &Links, q0: &[f64; 3]) -> Self {
        let eps = 1e-3 * links.wavelength_m;
        let at: [[[f64; 3]; 2]; 2] = std::array::from_fn(|axis| {
            std::array::from_fn(|side| {
                let mut q = *q0;
                q[axis] += if side == 0 { eps } else { -eps };
                q
            })
        });
        let h_ru = std::array::from_fn(|axis| {
            std::array::from_fn(|side| {
                let mut h = vec![Complex64::new(0.0, 0.0); links.elements()];
                links.irs_uav(&at[axis][side], &mut h);
                h
            })
        });
        Shifted { eps, h_ru, at }
    }

    /// ∇_xy |h(q)|² at q0 by central differences (error O((2πε/λ)²) relative).
    /// `reflections`: the phases' coefficients ([`Links::reflections`]).
    fn gradient(&self, links: &Links, source: Source, reflections: &[Complex64]) -> [f64; 2] {
        std::array::from_fn(|axis| {
            let g = |side: usize| {
                links
                    .total_channel_reflected(
                        source,
                        &self.at[axis][side],
                        &self.h_ru[axis][side],
                        reflections,
                    )
                    .norm_sqr()
            };
            (g(0) - g(1)) / (2.0 * self.eps)
        })
    }
}

impl Frozen {
    fn new(
        links: &Links,
        source: Source,
        q0: &[f64; 3],
        h_ru: &[Complex64],
        reflections: &[Complex64],
    ) -> Self {
        let node = *links.position(source);
        let d_direct = distance(&node, q0);
        let direct = links.direct(source, q0);
        let c1 = direct * d_direct;
        let (c2, d_irs) = if links.elements() > 0 {
            let cascaded = links.total_channel_reflected(source, q0, h_ru, reflections) - direct;
            let d = distance(&links.irs.position, q0);
            (cascaded * d, d)
        } else {
            (Complex64::new(0.0, 0.0), 1.0)
        };
        let c = [c1, c2];
        let a = std::array::from_fn(|i| std::array::from_fn(|l| (c[i] * c[l].conj()).re));
        Frozen {
            links: [
                Link { node, d0: d_direct },
                Link {
                    node: links.irs.position,
                    d0: d_irs,
                },
            ],
            a,
        }
    }

    fn delta0(&self) -> [f64; 2] {
        [1.0 / self.links[0].d0, 1.0 / self.links[1].d0]
    }

    fn value(&self) -> f64 {
        let d = self.delta0();
        (0..2)
            .map(|i| (0..2).map(|l| d[i] * self.a[i][l] * d[l]).sum::<f64>())
            .sum()
    }

    /// w_i δ0_i: the slope along each link times its δ0 (the scaled slack's coefficient).
    fn scaled_slopes(&self) -> [f64; 2] {
        let d = self.delta0();
        std::array::from_fn(|i| 2.0 * (self.a[i][0] * d[0] + self.a[i][1] * d[1]) * d[i])
    }

    fn lambda_max(&self) -> f64 {
        let [[a, b], [_, c]] = self.a;
        0.5 * (a + c) + (0.25 * (a - c).powi(2) + b * b).sqrt()
    }
}

struct Builder<'a> {
    prob: ConicProblem,
    scenario: &'a Scenario,
    scale_m: f64,
}

impl Builder<'_> {
    fn xy(n: usize) -> (usize, usize) {
        (2 * n, 2 * n + 1)
    }

    /// A slack x = ξ/δ0 on the inverse distance from waypoint n to `link.node`, and the
    /// bound it is held to as the chain solver takes it.
    fn slack(&mut self, n: usize, link: &Link, q0: &[f64; 3], side: Side) -> (usize, Slack) {
        let x = self.prob.add_var();
        let (xi, yi) = Self::xy(n);
        let l = self.scale_m;
        let d0 = link.d0;
        let p = link.node;
        let dz = self.scenario.altitude_m - p[2];
        let bound = match side {
            Side::Below => {
                // F(q)/d0² ≤ 3 − 2x  (tangent of x^{−2} at 1)
                let t = Affine::constant(3.0 - dz * dz / (d0 * d0)).with(x, -2.0);
                let z1 = Affine::constant(-p[0] / d0).with(xi, l / d0);
                let z2 = Affine::constant(-p[1] / d0).with(yi, l / d0);
                self.square_below(vec![z1, z2], t);
                Slack::Below {
                    node: [p[0], p[1]],
                    dz2: dz * dz,
                    d0,
                    scale: l,
                }
            }
            Side::Above => {
                // x^{−2} ≤ F̃/d0², F̃ = d0² + 2(q0 − p)·(q − q0)
                let gx = 2.0 * (q0[0] - p[0]) / (d0 * d0);
                let gy = 2.0 * (q0[1] - p[1]) / (d0 * d0);
                let t = Affine::constant(1.0 - gx * q0[0] - gy * q0[1])
                    .with(xi, gx * l)
                    .with(yi, gy * l);
                self.inverse_square_below(Affine::var(x, 1.0), t);
                Slack::Above {
                    g: [gx, gy],
                    q0: [q0[0], q0[1]],
                    scale: l,
                }
            }
        };
        (x, bound)
    }

    /// 1/x² ≤ t with x > 0, as two second-order cones: x·y ≥ 1 and y² ≤ t. (Power cones
    /// would do in one, but clarabel needs fewer iterations on symmetric cones.)
    fn inverse_square_below(&mut self, x: Affine, t: Affine) {
        let y = self.prob.add_var();
        self.product_above(x, Affine::var(y, 1.0), Affine::constant(1.0));
        self.square_below(vec![Affine::var(y, 1.0)], t);
    }

    /// a·b ≥ c², a, b ≥ 0, as ‖(a − b, 2c)‖ ≤ a + b.
    fn product_above(&mut self, a: Affine, b: Affine, c: Affine) {
        let mut sum = a.clone();
        sum.constant += b.constant;
        sum.terms.extend(b.terms.iter().copied());
        let mut diff = a;
        diff.constant -= b.constant;
        diff.terms.extend(b.terms.iter().map(|&(i, v)| (i, -v)));
        let mut twice = c;
        twice.constant *= 2.0;
        twice.terms.iter_mut().for_each(|(_, v)| *v *= 2.0);
        self.prob
            .add_cone(SupportedConeT::SecondOrderConeT(3), vec![sum, diff, twice]);
    }

    /// ‖z‖² ≤ t as the second-order cone ‖(z, (t − 1)/2)‖ ≤ (t + 1)/2.
    fn square_below(&mut self, z: Vec<Affine>, t: Affine) {
        let mut rows = Vec::with_capacity(z.len() + 2);
        let mut head = t.clone();
        head.constant = 0.5 * (t.constant + 1.0);
        head.terms.iter_mut().for_each(|(_, a)| *a *= 0.5);
        let mut tail = t;
        tail.constant = 0.5 * (tail.constant - 1.0);
        tail.terms.iter_mut().for_each(|(_, a)| *a *= 0.5);
        rows.push(head);
        rows.extend(z);
        rows.push(tail);
        let dim = rows.len();
        self.prob
            .add_cone(SupportedConeT::SecondOrderConeT(dim), rows);
    }
}

/// The flight's propulsion energy as the sub-problem's variables give it, in J: a constant,
/// linear terms and squares (tight at the expansion point).
#[derive(Default)]
struct EnergyBound {
    constant: f64,
    linear: Vec<(usize, f64)>,
    squares: Vec<(usize, f64)>,
    /// Each slot's segment as the chain solver takes it (n = 1 … N).
    segments: Vec<SegmentVars>,
}

/// One segment's variables and energy terms: v̂, ŵ and e with their coefficients in J, the
/// induced factor's tangent point and ℓ = `ell0` + `ell_u`·ΔX, the part of L0 without e
/// (ΔX = X_n − X_{n−1}, scaled).
struct SegmentVars {
    vhat: usize,
    what: usize,
    e: usize,
    vhat_sq_j: f64,
    what_j: f64,
    e_j: f64,
    e0: f64,
    ell0: f64,
    ell_u: [f64; 2],
}

impl EnergyBound {
    fn at(&self, x: &[f64]) -> f64 {
        self.constant
            + self.linear.iter().map(|&(i, a)| a * x[i]).sum::<f64>()
            + self
                .squares
                .iter()
                .map(|&(i, a)| a * x[i] * x[i])
                .sum::<f64>()
    }
}

/// The lower bound on the throughput, in bits: a constant and linear terms, each device's
/// share of them (for its demand), and the exact throughput at the expansion point.
struct RateBound {
    constant: f64,
    terms: Vec<(usize, f64)>,
    per_device: Vec<(f64, Vec<(usize, f64)>)>,
    at_start_bits: f64,
    /// Whether every slot took the exact slope's linear model (no variables or cones of
    /// its own).
    linear_only: bool,
    /// The bound model's slots as the chain solver takes them: (waypoint, its term, the
    /// variables s and γ).
    bound_slots: Vec<(usize, SlotRate, usize, usize)>,
}

impl RateBound {
    fn at(&self, x: &[f64]) -> f64 {
        self.constant + self.terms.iter().map(|&(i, a)| a * x[i]).sum::<f64>()
    }
}

impl Builder<'_> {
    /// Waypoints: the endpoints fixed, the rest inside the trust region around `q0`.
    fn waypoints(&mut self, q0: &[[f64; 3]], trust_radius_m: f64) {
        let (scenario, scale_m) = (self.scenario, self.scale_m);
        let n_slots = scenario.slots();
        for (n, fixed) in [(0, scenario.start), (n_slots, scenario.end)] {
            let (xi, yi) = Builder::xy(n);
            self.prob.add_cone(
                SupportedConeT::ZeroConeT(2),
                vec![
                    Affine::constant(-fixed[0] / scale_m).with(xi, 1.0),
                    Affine::constant(-fixed[1] / scale_m).with(yi, 1.0),
                ],
            );
        }
        for (n, q) in q0.iter().enumerate().take(n_slots).skip(1) {
            let (xi, yi) = Builder::xy(n);
            self.prob.add_cone(
                SupportedConeT::SecondOrderConeT(3),
                vec![
                    Affine::constant(trust_radius_m / scale_m),
                    Affine::constant(-q[0] / scale_m).with(xi, 1.0),
                    Affine::constant(-q[1] / scale_m).with(yi, 1.0),
                ],
            );
        }
    }

    /// Energy: per slot v̂ (speed / v_ref), ŵ ≥ v̂³ and e (the induced factor), expanded
    /// around `q0`.
    fn energy(&mut self, q0: &[[f64; 3]]) -> EnergyBound {
        let (scenario, scale_m) = (self.scenario, self.scale_m);
        let prop = &scenario.propulsion;
        let dt = scenario.slot_s;
        let v_ref = scenario.max_speed_mps;
        let v0 = prop.induced_velocity_mps;
        let mut bound = EnergyBound::default();
        for n in 1..=scenario.slots() {
            let (x1, y1) = Builder::xy(n);
            let (x0, y0) = Builder::xy(n - 1);
            let vhat = self.prob.add_var();
            let what = self.prob.add_var();
            let e = self.prob.add_var();
            // ‖Δq‖/Δt ≤ v_ref v̂ and v̂ ≤ V_max / v_ref
            self.prob.add_cone(
                SupportedConeT::SecondOrderConeT(3),
                vec![
                    Affine::var(vhat, v_ref * dt / scale_m),
                    Affine::var(x1, 1.0).with(x0, -1.0),
                    Affine::var(y1, 1.0).with(y0, -1.0),
                ],
            );
            self.prob.add_cone(
                SupportedConeT::NonnegativeConeT(1),
                vec![Affine::constant(scenario.max_speed_mps / v_ref).with(vhat, -1.0)],
            );
            // ŵ ≥ v̂³ ⇔ ∃ σ: σ ≥ v̂², σ² ≤ ŵ v̂ (then v̂⁴ ≤ σ² ≤ ŵ v̂)
            let sq = self.prob.add_var();
            self.square_below(vec![Affine::var(vhat, 1.0)], Affine::var(sq, 1.0));
            self.product_above(
                Affine::var(what, 1.0),
                Affine::var(vhat, 1.0),
                Affine::var(sq, 1.0),
            );
            // e² L0 ≥ 1, L0 = 2e0 e − e0² + (2Δq0·Δq − ‖Δq0‖²)/(v0Δt)²
            let dq0 = [q0[n][0] - q0[n - 1][0], q0[n][1] - q0[n - 1][1]];
            let speed0 = dq0[0].hypot(dq0[1]) / dt;
            let e0 = propulsion::induced_factor(prop, speed0);
            let c = 1.0 / (v0 * dt).powi(2);
            let l0 = Affine::constant(-e0 * e0 - c * (dq0[0].powi(2) + dq0[1].powi(2)))
                .with(e, 2.0 * e0)
                .with(x1, 2.0 * c * dq0[0] * scale_m)
                .with(x0, -2.0 * c * dq0[0] * scale_m)
                .with(y1, 2.0 * c * dq0[1] * scale_m)
                .with(y0, -2.0 * c * dq0[1] * scale_m);
            self.inverse_square_below(Affine::var(e, 1.0), l0);
            let segment = SegmentVars {
                vhat,
                what,
                e,
                vhat_sq_j: dt * 3.0 * prop.blade_profile_w * v_ref * v_ref
                    / prop.tip_speed_mps.powi(2),
                what_j: dt * propulsion::parasite_coefficient(prop) * v_ref.powi(3),
                e_j: dt * prop.induced_w,
                e0,
                ell0: -c * (dq0[0].powi(2) + dq0[1].powi(2)),
                ell_u: [2.0 * c * dq0[0] * scale_m, 2.0 * c * dq0[1] * scale_m],
            };
            bound.constant += dt * prop.blade_profile_w;
            bound.squares.push((vhat, segment.vhat_sq_j));
            bound.linear.push((e, segment.e_j));
            bound.linear.push((what, segment.what_j));
            bound.segments.push(segment);
        }
        bound
    }

    /// Throughput: per slot with a transmitting device, s, γ and the link slacks (C1, C2);
    /// with `exact_slope` (and an IRS), the slot's first-order model instead
    /// ([`rate_slope`]), no variables of its own.
    fn throughput(
        &mut self,
        links: &Links,
        design: &Design,
        trust_radius_m: f64,
        exact_slope: bool,
    ) -> RateBound {
        let scenario = self.scenario;
        let bits_per_slot = scenario.slot_s * scenario.bandwidth_hz;
        let mut bound = RateBound {
            constant: 0.0,
            terms: Vec::new(),
            per_device: vec![(0.0, Vec::new()); scenario.devices()],
            at_start_bits: 0.0, // exact, since every bound is tight at q0
            linear_only: true,
            bound_slots: Vec::new(),
        };
        let channels: Vec<Option<SlotChannel>> = (1..=scenario.slots())
            .into_par_iter()
            .map(|n| SlotChannel::at(links, design, n, exact_slope))
            .collect();
        for (n, channel) in (1..).zip(channels) {
            let Some(SlotChannel {
                k,
                signal,
                jams,
                g0,
                sinr0,
                slope,
            }) = channel
            else {
                continue;
            };
            let q = &design.trajectory[n];
            if let Some(slope) = slope {
                let slope = slope.map(|v| bits_per_slot * v);
                let bits0 = bits_per_slot * (1.0 + sinr0).log2();
                self.linear_rate_terms(&mut bound, n, k, q, bits0, slope);
                continue;
            }
            bound.linear_only = false;
            let slope = std::f64::consts::LOG2_E * sinr0 / (1.0 + sinr0);
            let s = self.prob.add_var();
            let gamma = self.prob.add_var();
            bound.at_start_bits += bits_per_slot * (1.0 + sinr0).log2();
            bound.constant += bits_per_slot * ((1.0 + sinr0).log2() + 2.0 * slope);
            bound.terms.push((s, -bits_per_slot * slope));
            bound.terms.push((gamma, -bits_per_slot * slope));
            let own = &mut bound.per_device[k];
            own.0 += bits_per_slot * ((1.0 + sinr0).log2() + 2.0 * slope);
            own.1.push((s, -bits_per_slot * slope));
            own.1.push((gamma, -bits_per_slot * slope));
            let active = if links.elements() > 0 { 2 } else { 1 };
            let signal = self.signal_bound(n, q, &signal, s, active);
            let (jamming, curvature) =
                self.jamming_bound(n, q, &jams, g0, gamma, active, trust_radius_m);
            let term = SlotRate {
                weight: bits_per_slot * slope,
                signal,
                jamming,
                curvature,
                floor: 1.0 / g0,
            };
            bound.bound_slots.push((n, term, s, gamma));
        }
        bound
    }

    /// The exact-slope model of slot `n`'s throughput (device `k`, waypoint `q0`): `bits0`
    /// plus `slope` · (q − q0) in the horizontal plane, `slope` in bit/m.
    fn linear_rate_terms(
        &mut self,
        bound: &mut RateBound,
        n: usize,
        k: usize,
        q0: &[f64; 3],
        bits0: f64,
        slope: [f64; 2],
    ) {
        let (xi, yi) = Builder::xy(n);
        let constant = bits0 - slope[0] * q0[0] - slope[1] * q0[1];
        let terms = [(xi, slope[0] * self.scale_m), (yi, slope[1] * self.scale_m)];
        bound.at_start_bits += bits0;
        bound.constant += constant;
        bound.terms.extend(terms);
        let own = &mut bound.per_device[k];
        own.0 += constant;
        own.1.extend(terms);
    }

    /// s · t ≥ 1, t = 1 + Σ c_i (x_i − 1), c_i = w_i δ0_i / f0: the served device's gain in
    /// slot `n` bounded below through sign-directed slacks; returns each (c_i, slack bound).
    fn signal_bound(
        &mut self,
        n: usize,
        q: &[f64; 3],
        signal: &Frozen,
        s: usize,
        active: usize,
    ) -> Vec<(f64, Slack)> {
        let mut slacks = Vec::new();
        let f0 = signal.value();
        let coeff = signal.scaled_slopes().map(|w| w / f0);
        let mut t = Affine::constant(1.0);
        for i in 0..active {
            if coeff[i] == 0.0 {
                continue;
            }
            let side = if coeff[i] > 0.0 {
                Side::Below
            } else {
                Side::Above
            };
            let (x, bound) = self.slack(n, &signal.links[i], q, side);
            slacks.push((coeff[i], bound));
            t.constant -= coeff[i];
            t.add(x, coeff[i]);
        }
        self.product_above(Affine::var(s, 1.0), t, Affine::constant(1.0));
        slacks
    }

    /// γ − 1 − Σ_j Σ_i a_ji (x_ji − 1) ≥ (Σ_j β_j) ‖X − X0‖², and G ≥ σ² (γ ≥ 1/G0): the sum
    /// over the jammers of each one's upper bound on its gain in slot `n`. Returns each
    /// (a_ji, slack bound) and Σ_j β_j.
    #[allow(clippy::too_many_arguments)]
    fn jamming_bound(
        &mut self,
        n: usize,
        q: &[f64; 3],
        jams: &[(Frozen, f64)],
        g0: f64,
        gamma: usize,
        active: usize,
        trust_radius_m: f64,
    ) -> (Vec<(f64, Slack)>, f64) {
        let mut slacks = Vec::new();
        let (scenario, scale_m) = (self.scenario, self.scale_m);
        let mut t = Affine::var(gamma, 1.0);
        t.constant = -1.0;
        let mut beta = 0.0;
        for (jam, pj) in jams {
            let coeff = jam.scaled_slopes().map(|w| pj * w / g0);
            let mut kappa = 0.0;
            for i in 0..active {
                let link = &jam.links[i];
                let dz = (scenario.altitude_m - link.node[2]).abs();
                let d_min = (link.d0 - trust_radius_m).max(dz).max(1e-9 * link.d0);
                kappa += 1.0 / (d_min * link.d0).powi(2);
                if coeff[i] == 0.0 {
                    continue;
                }
                let side = if coeff[i] > 0.0 {
                    Side::Above
                } else {
                    Side::Below
                };
                let (x, bound) = self.slack(n, link, q, side);
                slacks.push((coeff[i], bound));
                t.constant += coeff[i];
                t.add(x, -coeff[i]);
            }
            beta += pj * jam.lambda_max() * kappa * scale_m * scale_m / g0;
        }
        let (xi, yi) = Builder::xy(n);
        let root = beta.sqrt();
        self.square_below(
            vec![
                Affine::constant(-root * q[0] / scale_m).with(xi, root),
                Affine::constant(-root * q[1] / scale_m).with(yi, root),
            ],
            t,
        );
        self.prob.add_cone(
            SupportedConeT::NonnegativeConeT(1),
            vec![Affine::constant(-1.0 / g0).with(gamma, 1.0)],
        );
        (slacks, beta)
    }

    /// Demands: each device's rate bound, a lower bound on its bits at frozen phases, covers
    /// its min_throughput_bits (tight at q0, where the design meets them).
    fn demands(&mut self, rate: &RateBound) {
        for (k, need) in self.scenario.demands_bits().into_iter().enumerate() {
            if need <= 0.0 {
                continue;
            }
            let (constant, terms) = &rate.per_device[k];
            let mut row = Affine::constant((constant - need) / need);
            for &(i, a) in terms {
                row.add(i, a / need);
            }
            self.prob
                .add_cone(SupportedConeT::NonnegativeConeT(1), vec![row]);
        }
    }
}

/// The exact slope of log2(1 + SINR) in the horizontal plane (per m) of one slot at q0,
/// device `k`'s gain `f0`, G0 = 1 + Σ_j (p_j/σ²) g_j = `g0` (`pj`: each p_j/σ², in the
/// order of [`Links::jammer_sources`]), SINR `sinr0`: log2(e)·SINR/(1 + SINR) times
/// ∇g_k/g_k − Σ_j (p_j/σ²) ∇g_j / G0, each ∇g the exact channel's ([`Shifted::gradient`]),
/// the phases held (`reflections`, their coefficients).
#[allow(clippy::too_many_arguments)]
fn rate_slope(
    links: &Links,
    k: usize,
    f0: f64,
    g0: f64,
    sinr0: f64,
    pj: impl Iterator<Item = f64>,
    reflections: &[Complex64],
    shifted: &Shifted,
) -> [f64; 2] {
    let own = shifted.gradient(links, Source::Device(k), reflections);
    let mut jam_slope = [0.0; 2];
    for (pj, source) in pj.zip(links.jammer_sources()) {
        let g = shifted.gradient(links, source, reflections);
        jam_slope = std::array::from_fn(|a| jam_slope[a] + pj * g[a]);
    }
    let c = std::f64::consts::LOG2_E * sinr0 / (1.0 + sinr0);
    std::array::from_fn(|a| c * (own[a] / f0 - jam_slope[a] / g0))
}

/// The sub-problem's constraints in the chain solver's form ([`super::chain`]):
/// the scaled expansion point (endpoints at the scenario's), the trust radius and the
/// longest segment, scaled, and v̂ = κ‖ΔX‖.
struct ChainForm {
    start: Vec<[f64; 2]>,
    trust: f64,
    max_step: f64,
    kappa: f64,
    vars: usize,
}

impl ChainForm {
    fn new(
        scenario: &Scenario,
        q0: &[[f64; 3]],
        trust_radius_m: f64,
        scale_m: f64,
        vars: usize,
    ) -> ChainForm {
        let n_slots = scenario.slots();
        let mut start: Vec<[f64; 2]> = q0
            .iter()
            .map(|q| [q[0] / scale_m, q[1] / scale_m])
            .collect();
        start[0] = [scenario.start[0] / scale_m, scenario.start[1] / scale_m];
        start[n_slots] = [scenario.end[0] / scale_m, scenario.end[1] / scale_m];
        ChainForm {
            start,
            trust: trust_radius_m / scale_m,
            max_step: scenario.max_speed_mps * scenario.slot_s / scale_m,
            kappa: scale_m / (scenario.max_speed_mps * scenario.slot_s),
            vars,
        }
    }

    /// The Dinkelbach step's minimizer at weight `lambda` as the conic form's variable
    /// vector (the eliminated v̂, ŵ, e at their tight values), or `None` where the chain
    /// solver does not apply.
    fn solve(
        &self,
        rate: &RateBound,
        energy: &EnergyBound,
        lambda: f64,
        norm: f64,
    ) -> Option<Vec<f64>> {
        let points = self.start.len();
        let mut linear = vec![[0.0; 2]; points];
        let mut rates = Vec::new();
        if rate.linear_only {
            for &(i, a) in &rate.terms {
                *linear.get_mut(i / 2)?.get_mut(i % 2)? -= a / norm;
            }
        } else {
            // The bound model: every rate term is on a slot's s and γ.
            rates = vec![None; points];
            for (n, term) in rate.bound_slots.iter().map(|b| (b.0, &b.1)) {
                let normalized = SlotRate {
                    weight: term.weight / norm,
                    ..term.clone()
                };
                *rates.get_mut(n)? = Some(normalized);
            }
        }
        let weight = lambda / norm;
        let segments: Vec<Segment> = energy
            .segments
            .iter()
            .map(|v| Segment {
                quadratic: weight * v.vhat_sq_j * self.kappa * self.kappa,
                cubic: weight * v.what_j * self.kappa.powi(3),
                induced: weight * v.e_j,
                e0: v.e0,
                ell0: v.ell0,
                ell_u: v.ell_u,
            })
            .collect();
        let chain = ChainProblem {
            start: self.start.clone(),
            linear,
            segments,
            trust: self.trust,
            max_step: self.max_step,
            rates,
        };
        let xy = chain.solve()?;
        let mut x = vec![0.0; self.vars];
        for (n, p) in xy.iter().enumerate() {
            let (xi, yi) = Builder::xy(n);
            (x[xi], x[yi]) = (p[0], p[1]);
        }
        for (n, (v, seg)) in energy.segments.iter().zip(&chain.segments).enumerate() {
            let u = [xy[n + 1][0] - xy[n][0], xy[n + 1][1] - xy[n][1]];
            let vhat = self.kappa * u[0].hypot(u[1]);
            let ell = seg.ell0 + seg.ell_u[0] * u[0] + seg.ell_u[1] * u[1];
            x[v.vhat] = vhat;
            x[v.what] = vhat.powi(3);
            x[v.e] = seg.induced_factor(ell, seg.e0);
        }
        let tight = chain.rate_variables(&xy);
        for &(n, _, s, gamma) in &rate.bound_slots {
            (x[s], x[gamma]) = tight[n]?;
        }
        Some(x)
    }
}

/// Dinkelbach on the surrogate EE rate / energy over the constraints of `prob`, from the
/// expansion point's ratio: returns the best point, its surrogate EE and the conic solves run.
/// With `chain`, each step is first tried on the chain solver; the last value says whether
/// it solved every step.
fn dinkelbach(
    prob: &ConicProblem,
    rate: &RateBound,
    energy: &EnergyBound,
    energy0: f64,
    settings: &DinkelbachSettings,
    chain: Option<&ChainForm>,
) -> Result<(Vec<f64>, f64, usize, bool)> {
    let norm = rate.at_start_bits.max(f64::MIN_POSITIVE);
    let mut lambda = rate.at_start_bits / energy0;
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut iterations = 0;
    let mut by_chain = chain.is_some();
    // At least one iteration, whatever the settings: the proposal is its result.
    for _ in 0..settings.max_iterations.max(1) {
        iterations += 1;
        let x = match chain.and_then(|c| c.solve(rate, energy, lambda, norm)) {
            Some(x) => x,
            None => {
                by_chain = false;
                let mut prob = prob.clone();
                for &(i, a) in &rate.terms {
                    prob.add_linear(i, -a / norm);
                }
                for &(i, a) in &energy.linear {
                    prob.add_linear(i, lambda * a / norm);
                }
                for &(i, a) in &energy.squares {
                    prob.add_square(i, lambda * a / norm);
                }
                prob.solve("trajectory")?
            }
        };
        let (r, e) = (rate.at(&x), energy.at(&x));
        let gap = r - lambda * e;
        let ratio = r / e;
        let improved = best.as_ref().is_none_or(|(_, b)| ratio > *b);
        if improved {
            best = Some((x, ratio));
        }
        if gap <= settings.tolerance * norm || !improved {
            break;
        }
        lambda = ratio;
    }
    let (x, surrogate_ee) = best.expect("at least one Dinkelbach iteration ran");
    Ok((x, surrogate_ee, iterations, by_chain))
}

/// Builds and solves the SCA sub-problem around `design` and returns the Dinkelbach optimum;
/// with `exact_slope`, its gains carry the exact slope (see the module docs). Returns
/// `Ok(None)` when the design moves no bits (nothing for the trajectory to improve).
pub fn propose(
    scenario: &Scenario,
    links: &Links,
    design: &Design,
    trust_radius_m: f64,
    settings: &DinkelbachSettings,
    exact_slope: bool,
) -> Result<Option<Proposal>> {
    let n_slots = scenario.slots();
    let q0 = &design.trajectory;
    let span = distance(&scenario.start, &scenario.end);
    let scale_m = (0.25 * span.max(scenario.max_step_m())).max(1.0);
    let mut b = Builder {
        prob: ConicProblem::new(2 * (n_slots + 1)),
        scenario,
        scale_m,
    };
    b.waypoints(q0, trust_radius_m);
    let energy = b.energy(q0);
    let rate = b.throughput(links, design, trust_radius_m, exact_slope);
    if rate.terms.is_empty() {
        return Ok(None);
    }
    b.demands(&rate);
    let energy0 = propulsion::flight_energy_j(&scenario.propulsion, q0, scenario.slot_s);
    let no_demands = scenario.demands_bits().iter().all(|&d| d <= 0.0);
    let chain_ready = rate.linear_only || rate.bound_slots.len() * 2 == rate.terms.len();
    let chain = (settings.chain && chain_ready && no_demands)
        .then(|| ChainForm::new(scenario, q0, trust_radius_m, scale_m, b.prob.vars()));
    let (x, surrogate_ee, iterations, by_chain) =
        dinkelbach(&b.prob, &rate, &energy, energy0, settings, chain.as_ref())?;
    let (surrogate_bits, surrogate_energy_j) = (rate.at(&x), energy.at(&x));
    let mut trajectory = (0..=n_slots)
        .map(|n| {
            let (xi, yi) = Builder::xy(n);
            [x[xi] * scale_m, x[yi] * scale_m, scenario.altitude_m]
        })
        .collect::<Vec<_>>();
    trajectory[0] = scenario.start;
    trajectory[n_slots] = scenario.end;
    Ok(Some(Proposal {
        trajectory,
        surrogate_ee,
        surrogate_bits,
        surrogate_energy_j,
        dinkelbach_iterations: iterations,
        by_chain,
    }))
}
