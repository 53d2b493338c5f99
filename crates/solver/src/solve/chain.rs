//! The trajectory sub-problem solved on its own structure: a barrier method whose Newton
//! systems are block tridiagonal, because the waypoints form a chain.
//!
//! Without demands, the sub-problem's only coupling runs along the flight: each slot's
//! throughput depends on its own waypoint, and each segment's energy on its two ends. Its
//! auxiliary variables are tight at the optimum, since the objective charges each of them
//! and only one of their bounds binds, so they can be eliminated:
//! - the energy's scaled speed v̂, ŵ ≥ v̂³ and the induced factor e, per segment;
//! - with the exact slope, the throughput is linear in the waypoints already;
//! - in the bound model, each distance slack sits at the bound the sign of its coefficient
//!   makes binding ([`Slack`]) and s at 1/t, which leaves a convex term per slot
//!   ([`SlotRate`]); γ ≥ max(J, 1/G0) keeps one variable per slot (the max has a kink),
//!   eliminated from each Newton system by its Schur complement.
//!
//! What is left, in the scaled waypoints X_1 … X_{N−1} (X_0 and X_N fixed), u_n = X_n −
//! X_{n−1}:
//!
//! minimize Σ_n a_n·X_n + Σ_n [α_n ‖u_n‖² + β_n ‖u_n‖³ + c_n e_n(ℓ_n(u_n))] (+ the slots'
//! bound-model terms) subject to ‖u_n‖ ≤ s (the speed limit) and ‖X_n − X0_n‖ ≤ ρ (the
//! trust region),
//!
//! where e_n(ℓ) is the positive root of 2e0 e³ + (ℓ − e0²) e² = 1 (the conic model's
//! e² L0 ≥ 1 at equality) and ℓ_n is affine in u_n. That root is convex and decreasing in ℓ:
//! e′ = −e³ / (2(1 + e0 e³)) and e″ = 3e⁵ / (4(1 + e0 e³)³) > 0, by implicit
//! differentiation; ‖u‖² and ‖u‖³ are convex and twice differentiable. The barrier method
//! (log barriers on s² − ‖u_n‖², ρ² − ‖X_n − X0_n‖², γ − J and γ − 1/G0, Newton with a
//! feasible backtracking line search, the barrier weight raised 16-fold per centring) needs
//! a strictly feasible start: the expansion point X0 is one unless a segment there flies at
//! the speed limit, in which case [`ChainProblem::solve`] returns `None` and the caller
//! solves the conic form instead.
//!
//! Each Newton step costs O(N) (a block Thomas solve over 2 × 2 blocks); a solve runs a few
//! dozen of them, against the interior-point solver's sparse factorizations of the conic form
//! (five to fifteen cones per slot). The duality gap m/t is driven to [`GAP`], below the conic
//! solver's tolerance of 1e-7, so the two agree to that tolerance (a test compares them).

/// The barrier method stops at a duality gap (constraints / barrier weight) of this much, in
/// the objective's units (the normalized surrogate, of order 1).
pub const GAP: f64 = 1e-9;

/// One segment's energy: α ‖u‖² + β ‖u‖³ + c e(ℓ), ℓ = `ell0` + `ell_u`·u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// α: the coefficient of ‖u‖² (blade profile).
    pub quadratic: f64,
    /// β: the coefficient of ‖u‖³ (parasite).
    pub cubic: f64,
    /// c: the coefficient of the induced factor e.
    pub induced: f64,
    /// e0: the induced factor at the expansion point (the tangent's point).
    pub e0: f64,
    /// The constant of ℓ.
    pub ell0: f64,
    /// The gradient of ℓ in u.
    pub ell_u: [f64; 2],
}

impl Segment {
    /// The induced factor e(ℓ): the positive root of 2e0 e³ + (ℓ − e0²) e² − 1, by
    /// safeguarded Newton from `guess`.
    pub fn induced_factor(&self, ell: f64, guess: f64) -> f64 {
        let e0 = self.e0;
        let h = |e: f64| (2.0 * e0 * e + ell - e0 * e0) * e * e - 1.0;
        // h(0) = −1 and h grows without bound: bracket the root.
        let (mut lo, mut hi) = (0.0, guess.max(1e-3));
        while h(hi) < 0.0 {
            lo = hi;
            hi *= 2.0;
        }
        let mut e = if guess > 0.0 && guess < hi { guess } else { hi };
        for _ in 0..100 {
            let value = h(e);
            if value == 0.0 {
                return e;
            }
            if value < 0.0 {
                lo = e;
            } else {
                hi = e;
            }
            let slope = (6.0 * e0 * e + 2.0 * (ell - e0 * e0)) * e;
            let mut next = e - value / slope;
            if !(slope > 0.0 && next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - e).abs() <= 1e-15 * e {
                return next;
            }
            e = next;
        }
        e
    }

    /// The energy at `u` with its gradient and Hessian in u; `e` is e(ℓ(u)) (from
    /// [`Segment::induced_factor`]).
    fn terms(&self, u: [f64; 2], e: f64) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let r = u[0].hypot(u[1]);
        let (a, b) = (self.quadratic, self.cubic);
        let value = a * r * r + b * r * r * r + self.induced * e;
        // ∇(a r² + b r³) = (2a + 3b r) u; ∇² = (2a + 3b r) I + 3b u uᵀ / r.
        let radial = 2.0 * a + 3.0 * b * r;
        let mut grad = [radial * u[0], radial * u[1]];
        let mut hess = [[radial, 0.0], [0.0, radial]];
        if r > 0.0 {
            for (i, row) in hess.iter_mut().enumerate() {
                for (j, h) in row.iter_mut().enumerate() {
                    *h += 3.0 * b * u[i] * u[j] / r;
                }
            }
        }
        let w = 1.0 + self.e0 * e * e * e;
        let first = -e * e * e / (2.0 * w);
        let second = 3.0 * e.powi(5) / (4.0 * w * w * w);
        for i in 0..2 {
            grad[i] += self.induced * first * self.ell_u[i];
            for j in 0..2 {
                hess[i][j] += self.induced * second * self.ell_u[i] * self.ell_u[j];
            }
        }
        (value, grad, hess)
    }
}

/// The chain problem: see the module docs.
#[derive(Clone, Debug)]
pub struct ChainProblem {
    /// X0_n for n = 0 … N (scaled); X_0 and X_N are fixed there.
    pub start: Vec<[f64; 2]>,
    /// a_n for n = 0 … N (the endpoints' entries are not used).
    pub linear: Vec<[f64; 2]>,
    /// Segment n = 1 … N joins X_{n−1} and X_n (N entries).
    pub segments: Vec<Segment>,
    /// ρ, the trust region's radius (scaled).
    pub trust: f64,
    /// s, the longest segment (scaled).
    pub max_step: f64,
    /// The bound model's throughput at each waypoint n = 0 … N (`None` where its slot moves
    /// no bits); empty for the exact slope, whose throughput is `linear`.
    pub rates: Vec<Option<SlotRate>>,
}

/// The bound model's throughput term of one slot at its waypoint X: w·(1/t(X) + γ) with
/// γ ≥ J(X) and γ ≥ `floor`, where t(X) = 1 + Σ c (x(X) − 1) over `signal` and
/// J(X) = 1 + Σ c (x(X) − 1) over `jamming` + β‖X − X0‖², each x(X) the bound its
/// slack is held to ([`Slack`]). The slacks are eliminated at the bound that the sign of
/// their coefficient makes binding, which keeps 1/t and J convex; γ stays a variable of the
/// slot, because max(J, floor) has a kink.
#[derive(Clone, Debug, PartialEq)]
pub struct SlotRate {
    /// w: the weight of s + γ in the objective.
    pub weight: f64,
    /// The signal's slacks with their coefficients c.
    pub signal: Vec<(f64, Slack)>,
    /// The jammers' slacks with their coefficients c.
    pub jamming: Vec<(f64, Slack)>,
    /// β, the jamming bound's curvature (scaled).
    pub curvature: f64,
    /// γ's floor 1/G0 (the noise alone).
    pub floor: f64,
}

/// A distance slack at the bound it is held to, as a function of the scaled waypoint X
/// (q = L X horizontally, at the altitude).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Slack {
    /// x ≤ (3 − F/d0²)/2, F = ‖L X − p‖² + dz², the tangent of x⁻² at 1 (concave in X).
    Below {
        /// p, the node's horizontal position (m).
        node: [f64; 2],
        /// dz², the squared height of the UAV over the node (m²).
        dz2: f64,
        /// d0, the distance at the expansion point (m).
        d0: f64,
        /// L, the scale (m per unit of X).
        scale: f64,
    },
    /// x ≥ (1 + g·(L X − q0))^{−1/2}, the tangent of F/d0² at q0 (convex in X).
    Above {
        /// g = 2(q0 − p)/d0² (per m).
        g: [f64; 2],
        /// q0, the waypoint at the expansion point (m).
        q0: [f64; 2],
        /// L.
        scale: f64,
    },
}

impl Slack {
    /// x(X) with its gradient and Hessian in X; `None` outside its domain.
    fn at(&self, x: [f64; 2]) -> Option<Derivatives> {
        match *self {
            Slack::Below {
                node,
                dz2,
                d0,
                scale,
            } => {
                let r = [scale * x[0] - node[0], scale * x[1] - node[1]];
                let f = norm2(r) + dz2;
                let k = scale / (d0 * d0);
                let h = -scale * k;
                Some((
                    0.5 * (3.0 - f / (d0 * d0)),
                    [-k * r[0], -k * r[1]],
                    [[h, 0.0], [0.0, h]],
                ))
            }
            Slack::Above { g, q0, scale } => {
                let tangent = 1.0 + g[0] * (scale * x[0] - q0[0]) + g[1] * (scale * x[1] - q0[1]);
                if tangent.is_nan() || tangent <= 0.0 {
                    return None;
                }
                let lg = [scale * g[0], scale * g[1]];
                let value = tangent.powf(-0.5);
                let first = -0.5 * value / tangent;
                let second = 0.75 * value / (tangent * tangent);
                Some((
                    value,
                    [first * lg[0], first * lg[1]],
                    std::array::from_fn(|i| std::array::from_fn(|j| second * lg[i] * lg[j])),
                ))
            }
        }
    }
}

impl SlotRate {
    /// 1 + Σ c (x(X) − 1) over `slacks`, with its gradient and Hessian; `None` outside a
    /// slack's domain.
    fn sum(slacks: &[(f64, Slack)], x: [f64; 2]) -> Option<Derivatives> {
        let (mut value, mut grad, mut hess) = (1.0, [0.0; 2], [[0.0; 2]; 2]);
        for (c, slack) in slacks {
            let (v, g, h) = slack.at(x)?;
            value += c * (v - 1.0);
            for i in 0..2 {
                grad[i] += c * g[i];
                for j in 0..2 {
                    hess[i][j] += c * h[i][j];
                }
            }
        }
        Some((value, grad, hess))
    }

    /// 1/t(X) with its gradient and Hessian; `None` where t ≤ 0 or outside a slack's domain.
    fn signal_term(&self, x: [f64; 2]) -> Option<Derivatives> {
        let (t, g, h) = Self::sum(&self.signal, x)?;
        if t.is_nan() || t <= 0.0 {
            return None;
        }
        // ∇(1/t) = −∇t/t², ∇²(1/t) = 2∇t∇tᵀ/t³ − ∇²t/t²
        let value = 1.0 / t;
        Some((
            value,
            [-g[0] * value * value, -g[1] * value * value],
            std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    2.0 * g[i] * g[j] * value * value * value - h[i][j] * value * value
                })
            }),
        ))
    }

    /// J(X) with its gradient and Hessian, X0 the expansion point; `None` outside a slack's
    /// domain.
    fn jamming_term(&self, x: [f64; 2], x0: [f64; 2]) -> Option<Derivatives> {
        let (mut value, mut grad, mut hess) = Self::sum(&self.jamming, x)?;
        let d = diff(x, x0);
        value += self.curvature * norm2(d);
        for i in 0..2 {
            grad[i] += 2.0 * self.curvature * d[i];
            hess[i][i] += 2.0 * self.curvature;
        }
        Some((value, grad, hess))
    }
}

/// A point of the chain with what the barrier method needs of it.
struct Point {
    x: Vec<[f64; 2]>,
    /// e_n at the point, for each segment (the next root's guess, too).
    induced: Vec<f64>,
    /// γ_n of each waypoint with a [`SlotRate`] (0 elsewhere).
    gamma: Vec<f64>,
}

/// What a waypoint's γ adds to its Newton system: the coupling b with X, the curvature c
/// and the gradient in γ.
#[derive(Clone, Copy)]
struct Local {
    coupling: [f64; 2],
    curvature: f64,
    grad: f64,
}

type Block = [[f64; 2]; 2];

/// A value with its gradient and Hessian in one waypoint.
type Derivatives = (f64, [f64; 2], Block);

impl ChainProblem {
    /// The minimizer, or `None` when the start is not strictly feasible (a segment at the
    /// speed limit) or the method fails (the caller then solves the conic form).
    pub fn solve(&self) -> Option<Vec<[f64; 2]>> {
        let n = self.segments.len();
        let rates_ok = self.rates.is_empty() || self.rates.len() == n + 1;
        if self.start.len() != n + 1 || self.linear.len() != n + 1 || !rates_ok {
            return None;
        }
        if n < 2 {
            return Some(self.start.clone());
        }
        let mut point = Point {
            x: self.start.clone(),
            induced: vec![0.0; n],
            gamma: vec![0.0; n + 1],
        };
        self.refresh(&mut point);
        // γ starts strictly above both of its bounds (J = 1 at the expansion point).
        let mut rate_slots = 0;
        for (k, rate) in self.rates.iter().enumerate() {
            if let Some(r) = rate {
                let (j, _, _) = r.jamming_term(point.x[k], self.start[k])?;
                point.gamma[k] = j.max(r.floor) + 1e-2 * j.abs().max(r.floor).max(1e-12);
                rate_slots += 1;
            }
        }
        self.barrier(&point)?;
        let constraints = (2 * n - 1 + 2 * rate_slots) as f64;
        let mut t = constraints;
        loop {
            self.centre(&mut point, t)?;
            if constraints / t <= GAP {
                return Some(point.x);
            }
            t *= 16.0;
        }
    }

    /// The bound model's s = 1/t(X_n) and γ_n = max(J(X_n), floor) at the waypoints `x`, for
    /// each waypoint with a [`SlotRate`] (tight, as at the conic form's optimum).
    pub fn rate_variables(&self, x: &[[f64; 2]]) -> Vec<Option<(f64, f64)>> {
        self.rates
            .iter()
            .enumerate()
            .map(|(k, rate)| {
                let r = rate.as_ref()?;
                let s = r.signal_term(x[k])?.0;
                let j = r.jamming_term(x[k], self.start[k])?.0;
                Some((s, j.max(r.floor)))
            })
            .collect()
    }

    /// e_n at `point`'s waypoints, from its previous values.
    fn refresh(&self, point: &mut Point) {
        for (k, seg) in self.segments.iter().enumerate() {
            let u = diff(point.x[k + 1], point.x[k]);
            let ell = seg.ell0 + seg.ell_u[0] * u[0] + seg.ell_u[1] * u[1];
            let guess = if point.induced[k] > 0.0 {
                point.induced[k]
            } else {
                seg.e0
            };
            point.induced[k] = seg.induced_factor(ell, guess);
        }
    }

    /// The barrier's value at `x`, or `None` outside the strict interior.
    fn barrier(&self, point: &Point) -> Option<f64> {
        let x = &point.x;
        let s2 = self.max_step * self.max_step;
        let r2 = self.trust * self.trust;
        let mut value = 0.0;
        for k in 0..self.segments.len() {
            let slack = s2 - norm2(diff(x[k + 1], x[k]));
            if slack.is_nan() || slack <= 0.0 {
                return None;
            }
            value -= slack.ln();
        }
        for k in 1..self.segments.len() {
            let slack = r2 - norm2(diff(x[k], self.start[k]));
            if slack.is_nan() || slack <= 0.0 {
                return None;
            }
            value -= slack.ln();
        }
        for (k, rate) in self.rates.iter().enumerate() {
            let Some(r) = rate else { continue };
            // The signal term's domain (t > 0) is the objective's; checked here with the rest.
            r.signal_term(x[k])?;
            let gamma = point.gamma[k];
            let above_j = gamma - r.jamming_term(x[k], self.start[k])?.0;
            let above_floor = gamma - r.floor;
            if !(above_j > 0.0 && above_floor > 0.0) {
                return None;
            }
            value -= above_j.ln() + above_floor.ln();
        }
        Some(value)
    }

    /// The objective Σ a_n·X_n + Σ segments' energy + the slots' rate terms at `point`.
    fn objective(&self, point: &Point) -> f64 {
        let n = self.segments.len();
        let linear: f64 = (1..n)
            .map(|k| self.linear[k][0] * point.x[k][0] + self.linear[k][1] * point.x[k][1])
            .sum();
        let energy: f64 = self
            .segments
            .iter()
            .enumerate()
            .map(|(k, seg)| {
                seg.terms(diff(point.x[k + 1], point.x[k]), point.induced[k])
                    .0
            })
            .sum();
        let rates: f64 = self
            .rates
            .iter()
            .enumerate()
            .filter_map(|(k, rate)| {
                let r = rate.as_ref()?;
                let s = r.signal_term(point.x[k]).map_or(f64::INFINITY, |v| v.0);
                Some(r.weight * (s + point.gamma[k]))
            })
            .sum();
        linear + energy + rates
    }

    /// t·objective + barrier at `point`, or `None` outside the interior.
    fn weighted(&self, point: &Point, t: f64) -> Option<f64> {
        let barrier = self.barrier(point)?;
        Some(t * self.objective(point) + barrier)
    }

    /// The gradient and the block-tridiagonal Hessian of t·objective + barrier in
    /// X_1 … X_{N−1}, each waypoint's γ eliminated (Schur complement): (gradient, diagonal
    /// blocks, blocks between n and n + 1, what each γ adds).
    #[allow(clippy::type_complexity)]
    fn derivatives(
        &self,
        point: &Point,
        t: f64,
    ) -> Option<(Vec<[f64; 2]>, Vec<Block>, Vec<Block>, Vec<Option<Local>>)> {
        let n = self.segments.len();
        let mut grad = vec![[0.0; 2]; n + 1];
        let mut diag = vec![[[0.0; 2]; 2]; n + 1];
        let mut off = vec![[[0.0; 2]; 2]; n + 1];
        let s2 = self.max_step * self.max_step;
        for (k, seg) in self.segments.iter().enumerate() {
            let u = diff(point.x[k + 1], point.x[k]);
            let (_, g, h) = seg.terms(u, point.induced[k]);
            let (bg, bh) = log_barrier(u, s2);
            let g = [t * g[0] + bg[0], t * g[1] + bg[1]];
            let h: Block = std::array::from_fn(|i| std::array::from_fn(|j| t * h[i][j] + bh[i][j]));
            // u = X_{k+1} − X_k
            for i in 0..2 {
                grad[k + 1][i] += g[i];
                grad[k][i] -= g[i];
                for j in 0..2 {
                    diag[k + 1][i][j] += h[i][j];
                    diag[k][i][j] += h[i][j];
                    off[k][i][j] -= h[i][j];
                }
            }
        }
        let r2 = self.trust * self.trust;
        for k in 1..n {
            let (bg, bh) = log_barrier(diff(point.x[k], self.start[k]), r2);
            for i in 0..2 {
                grad[k][i] += t * self.linear[k][i] + bg[i];
                for j in 0..2 {
                    diag[k][i][j] += bh[i][j];
                }
            }
        }
        let mut locals = vec![None; n + 1];
        for (k, rate) in self.rates.iter().enumerate() {
            let Some(r) = rate else { continue };
            let local = self.rate_derivatives(r, point, k, t, &mut grad[k], &mut diag[k])?;
            locals[k] = Some(local);
        }
        Some((grad, diag, off, locals))
    }

    /// Adds waypoint `k`'s rate term (weight·(1/t + γ), −log(γ − J), −log(γ − floor)) to
    /// its gradient and diagonal block, γ eliminated; returns what γ adds.
    fn rate_derivatives(
        &self,
        r: &SlotRate,
        point: &Point,
        k: usize,
        t: f64,
        grad: &mut [f64; 2],
        diag: &mut Block,
    ) -> Option<Local> {
        let x = point.x[k];
        let (_, sg, sh) = r.signal_term(x)?;
        let (j, jg, jh) = r.jamming_term(x, self.start[k])?;
        let gamma = point.gamma[k];
        let (above_j, above_floor) = (gamma - j, gamma - r.floor);
        // −log(γ − J): ∇_X = ∇J/(γ − J), ∂γ = −1/(γ − J); ∇²_XX = ∇²J/(γ − J) +
        // ∇J∇Jᵀ/(γ − J)², ∂γ∂X = −∇J/(γ − J)², ∂γγ = 1/(γ − J)².
        let mut a: Block = [[0.0; 2]; 2];
        let mut gx = [0.0; 2];
        for i in 0..2 {
            gx[i] = t * r.weight * sg[i] + jg[i] / above_j;
            for l in 0..2 {
                a[i][l] = t * r.weight * sh[i][l]
                    + jh[i][l] / above_j
                    + jg[i] * jg[l] / (above_j * above_j);
            }
        }
        let local = Local {
            coupling: [-jg[0] / (above_j * above_j), -jg[1] / (above_j * above_j)],
            curvature: 1.0 / (above_j * above_j) + 1.0 / (above_floor * above_floor),
            grad: t * r.weight - 1.0 / above_j - 1.0 / above_floor,
        };
        // Eliminate γ: A − b bᵀ/c, g_X − b g_γ/c.
        let (b, c) = (local.coupling, local.curvature);
        for i in 0..2 {
            grad[i] += gx[i] - b[i] * local.grad / c;
            for l in 0..2 {
                diag[i][l] += a[i][l] - b[i] * b[l] / c;
            }
        }
        Some(local)
    }

    /// Newton's method on t·objective + barrier from `point`, with a backtracking line
    /// search that stays inside; `None` if it does not converge.
    fn centre(&self, point: &mut Point, t: f64) -> Option<()> {
        let n = self.segments.len();
        let mut previous = f64::INFINITY;
        for _ in 0..100 {
            let (grad, diag, off, locals) = self.derivatives(point, t)?;
            let mut step = vec![[0.0; 2]; n + 1];
            step[1..n].copy_from_slice(&solve_tridiagonal(
                &grad[1..n],
                &diag[1..n],
                &off[1..n - 1],
            )?);
            // Each γ's step from its row: b·ΔX + c Δγ = g_γ (ΔX = 0 at a fixed endpoint).
            let gamma_step: Vec<f64> = locals
                .iter()
                .zip(&step)
                .map(|(local, d)| {
                    local.map_or(0.0, |l| {
                        (l.grad - l.coupling[0] * d[0] - l.coupling[1] * d[1]) / l.curvature
                    })
                })
                .collect();
            // The Newton decrement λ² = gᵀΔ over X and γ: with the reduced gradient
            // g′ = g_X − b g_γ/c and Δγ = (g_γ − b·ΔX)/c it is g′·ΔX + Σ g_γ²/c.
            let decrement: f64 = step[1..n]
                .iter()
                .zip(&grad[1..n])
                .map(|(d, g)| d[0] * g[0] + d[1] * g[1])
                .sum::<f64>()
                + locals
                    .iter()
                    .flatten()
                    .map(|l| l.grad * l.grad / l.curvature)
                    .sum::<f64>();
            if !decrement.is_finite() {
                return None;
            }
            // λ²/2 bounds the distance to the centre in t·objective, so 1e-9 leaves the
            // objective within 1e-9/t of it. Rounding alone keeps λ² near 1e-12 at t ~ 1e11
            // and more beyond: a small λ² that Newton's step no longer shrinks is converged.
            if decrement <= 1e-9 || (decrement <= 1e-6 && decrement > 0.25 * previous) {
                return Some(());
            }
            previous = decrement;
            let before = self.weighted(point, t)?;
            // Near the centre (λ² < 0.1) the full step is Newton's quadratic phase, and
            // rounding in t·objective (of order t) can hide its decrease: take it whole.
            let full = decrement < 0.1;
            let mut alpha = 1.0;
            let mut moved = false;
            for _ in 0..60 {
                let mut trial = Point {
                    x: point.x.clone(),
                    induced: point.induced.clone(),
                    gamma: point.gamma.clone(),
                };
                for k in 1..n {
                    trial.x[k][0] -= alpha * step[k][0];
                    trial.x[k][1] -= alpha * step[k][1];
                }
                for (g, d) in trial.gamma.iter_mut().zip(&gamma_step) {
                    *g -= alpha * d;
                }
                if self.barrier(&trial).is_some() {
                    self.refresh(&mut trial);
                    let after = self.weighted(&trial, t)?;
                    if full || after <= before - 0.25 * alpha * decrement {
                        *point = trial;
                        moved = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !moved {
                // Rounding bounds what the line search can see: a decrement this small
                // is converged for every purpose of the gap.
                return (decrement <= 1e-6).then_some(());
            }
        }
        None
    }
}

/// The gradient and Hessian of −log(c − ‖v‖²) in v.
fn log_barrier(v: [f64; 2], c: f64) -> ([f64; 2], Block) {
    let slack = c - norm2(v);
    let g = [2.0 * v[0] / slack, 2.0 * v[1] / slack];
    let h = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let eye = if i == j { 2.0 / slack } else { 0.0 };
            eye + 4.0 * v[i] * v[j] / (slack * slack)
        })
    });
    (g, h)
}

/// Solves H Δ = g for the symmetric block-tridiagonal H (diagonal blocks `diag`, blocks
/// `off[k]` between unknowns k and k + 1) by block elimination; `None` if a pivot block is
/// not positive definite.
fn solve_tridiagonal(g: &[[f64; 2]], diag: &[Block], off: &[Block]) -> Option<Vec<[f64; 2]>> {
    let p = g.len();
    let mut pivots: Vec<Block> = Vec::with_capacity(p);
    let mut y: Vec<[f64; 2]> = Vec::with_capacity(p);
    for k in 0..p {
        let (mut s, mut b) = (diag[k], g[k]);
        if k > 0 {
            // S_k = D_k − C_{k−1}ᵀ S_{k−1}⁻¹ C_{k−1}, y_k = g_k − C_{k−1}ᵀ S_{k−1}⁻¹ y_{k−1}
            let c = off[k - 1];
            let inv = inverse(pivots[k - 1])?;
            let m = mul(transpose(c), inv);
            let mc = mul(m, c);
            let my = apply(m, y[k - 1]);
            for i in 0..2 {
                b[i] -= my[i];
                for j in 0..2 {
                    s[i][j] -= mc[i][j];
                }
            }
        }
        pivots.push(s);
        y.push(b);
    }
    let mut x = vec![[0.0; 2]; p];
    for k in (0..p).rev() {
        let mut b = y[k];
        if k + 1 < p {
            let cx = apply(off[k], x[k + 1]);
            b = [b[0] - cx[0], b[1] - cx[1]];
        }
        x[k] = apply(inverse(pivots[k])?, b);
    }
    Some(x)
}

fn inverse(m: Block) -> Option<Block> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !(m[0][0] > 0.0 && det > 0.0) {
        return None;
    }
    Some([
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ])
}

fn mul(a: Block, b: Block) -> Block {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
}

fn transpose(a: Block) -> Block {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

fn apply(a: Block, v: [f64; 2]) -> [f64; 2] {
    [
        a[0][0] * v[0] + a[0][1] * v[1],
        a[1][0] * v[0] + a[1][1] * v[1],
    ]
}

fn diff(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm2(v: [f64; 2]) -> f64 {
    v[0] * v[0] + v[1] * v[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn induced_factor_is_the_propulsion_models_at_the_tangent_point() {
        // At u = u0, ℓ = v²/v0² and the root is e0 = induced_factor(v), which satisfies
        // e⁴ + e² v²/v0² = 1: the same root, to rounding (1e-14).
        let v0 = 4.03;
        for v in [0.0, 1.0, 5.0, 22.0, 60.0] {
            let x = v * v / (2.0 * v0 * v0);
            let e0 = (1.0 / ((1.0f64 + x * x).sqrt() + x)).sqrt();
            let seg = Segment {
                quadratic: 0.0,
                cubic: 0.0,
                induced: 1.0,
                e0,
                ell0: 0.0,
                ell_u: [0.0; 2],
            };
            for guess in [0.0, e0, 3.0 * e0, 0.01] {
                let e = seg.induced_factor(v * v / (v0 * v0), guess);
                assert!((e - e0).abs() <= 1e-14 * e0, "v = {v}: {e} against {e0}");
            }
        }
    }

    #[test]
    fn segment_derivatives_match_central_differences() {
        // Oracle: central differences of the value (step 1e-5, error ~1e-10 relative).
        let seg = Segment {
            quadratic: 0.7,
            cubic: 0.3,
            induced: 2.0,
            e0: 0.4,
            ell0: -1.5,
            ell_u: [3.0, -2.0],
        };
        let at = |u: [f64; 2]| {
            let ell = seg.ell0 + seg.ell_u[0] * u[0] + seg.ell_u[1] * u[1];
            seg.terms(u, seg.induced_factor(ell, seg.e0))
        };
        assert_derivatives(&at, [0.4, 0.25], 1e-5, (1e-7, 1.0), (1e-6, 1.0));
    }

    /// Central differences of `f`'s value and gradient at `x` (step `h`) against its
    /// gradient and Hessian, each within (relative tolerance, floor of the scale).
    fn assert_derivatives(
        f: &dyn Fn([f64; 2]) -> Derivatives,
        x: [f64; 2],
        h: f64,
        grad_tol: (f64, f64),
        hess_tol: (f64, f64),
    ) {
        let (_, grad, hess) = f(x);
        for i in 0..2 {
            let shifted = |d: f64| {
                let mut v = x;
                v[i] += d;
                f(v)
            };
            let (plus, minus) = (shifted(h), shifted(-h));
            let g = (plus.0 - minus.0) / (2.0 * h);
            let scale = grad[i].abs().max(grad_tol.1);
            assert!(
                (g - grad[i]).abs() <= grad_tol.0 * scale,
                "∂{i}: {g} {grad:?}"
            );
            for j in 0..2 {
                let d = (plus.1[j] - minus.1[j]) / (2.0 * h);
                let scale = hess[i][j].abs().max(hess_tol.1);
                assert!(
                    (d - hess[i][j]).abs() <= hess_tol.0 * scale,
                    "∂{i}{j}: {d} {hess:?}"
                );
            }
        }
    }

    #[test]
    fn slot_rate_derivatives_match_central_differences() {
        // Oracle: central differences of the values (step 1e-6 in X, whose scale is 100 m
        // here: error ~1e-8 relative).
        let below = Slack::Below {
            node: [30.0, -20.0],
            dz2: 100.0 * 100.0,
            d0: 120.0,
            scale: 100.0,
        };
        let above = Slack::Above {
            g: [0.004, -0.003],
            q0: [50.0, 40.0],
            scale: 100.0,
        };
        let rate = SlotRate {
            weight: 1.0,
            signal: vec![(0.6, below), (-0.3, above)],
            jamming: vec![(0.2, above), (-0.4, below)],
            curvature: 0.05,
            floor: 0.1,
        };
        let x0 = [0.5, 0.4];
        let x = [0.52, 0.37];
        assert_derivatives(
            &|x| rate.signal_term(x).unwrap(),
            x,
            1e-6,
            (1e-6, 1e-3),
            (1e-5, 1e-3),
        );
        let jamming = |x| rate.jamming_term(x, x0).unwrap();
        assert_derivatives(&jamming, x, 1e-6, (1e-6, 1e-3), (1e-5, 1e-3));
    }

    #[test]
    fn block_tridiagonal_solve_matches_a_dense_one() {
        // Oracle: nalgebra's LU on the assembled dense matrix (tolerance 1e-10: condition
        // numbers of order 10 here).
        let p = 7;
        let value = |k: usize, i: usize, j: usize| ((k * 7 + i * 3 + j * 5) % 11) as f64 / 11.0;
        let diag: Vec<Block> = (0..p)
            .map(|k| {
                let b = value(k, 0, 1) - 0.5;
                [[4.0 + value(k, 0, 0), b], [b, 4.0 + value(k, 1, 1)]]
            })
            .collect();
        let off: Vec<Block> = (0..p - 1)
            .map(|k| std::array::from_fn(|i| std::array::from_fn(|j| value(k, i, j) - 0.5)))
            .collect();
        let g: Vec<[f64; 2]> = (0..p).map(|k| [value(k, 1, 0), -value(k, 0, 0)]).collect();
        let x = solve_tridiagonal(&g, &diag, &off).expect("positive definite");
        let mut dense = nalgebra::DMatrix::<f64>::zeros(2 * p, 2 * p);
        for k in 0..p {
            for i in 0..2 {
                for j in 0..2 {
                    dense[(2 * k + i, 2 * k + j)] = diag[k][i][j];
                    if k + 1 < p {
                        dense[(2 * k + i, 2 * k + 2 + j)] = off[k][i][j];
                        dense[(2 * k + 2 + j, 2 * k + i)] = off[k][i][j];
                    }
                }
            }
        }
        let rhs = nalgebra::DVector::from_iterator(2 * p, g.iter().flatten().copied());
        let want = dense.lu().solve(&rhs).expect("invertible");
        for k in 0..p {
            for i in 0..2 {
                assert!((x[k][i] - want[2 * k + i]).abs() <= 1e-10, "x[{k}][{i}]");
            }
        }
    }

    #[test]
    fn a_start_at_the_speed_limit_is_left_to_the_conic_form() {
        // Three waypoints 1 apart with a longest segment of 1: no strict interior at X0.
        let seg = Segment {
            quadratic: 1.0,
            cubic: 1.0,
            induced: 1.0,
            e0: 0.5,
            ell0: 0.0,
            ell_u: [0.0; 2],
        };
        let chain = ChainProblem {
            start: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
            linear: vec![[0.0; 2]; 3],
            segments: vec![seg; 2],
            trust: 0.5,
            max_step: 1.0,
            rates: Vec::new(),
        };
        assert!(chain.solve().is_none());
        let roomy = ChainProblem {
            max_step: 1.5,
            ..chain
        };
        let x = roomy.solve().expect("a strict interior");
        assert!(
            (x[1][0] - 1.0).abs() <= 1e-6 && x[1][1].abs() <= 1e-6,
            "{x:?}"
        );
    }
}
