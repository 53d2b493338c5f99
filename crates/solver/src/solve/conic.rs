//! Convex sub-problems as data: a small builder of clarabel's (P, q, A, b, cones).
//!
//! Each cone constraint is a list of affine expressions e_r = c_r + Σ a_ri x_i that must lie
//! in the cone; clarabel's form A x + s = b, s ∈ K is then b = c, A = −a, rows in cone order.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::error::{Error, Result, SubproblemStatus};

/// An affine expression c + Σ a_i x_i.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Affine {
    /// The constant c.
    pub constant: f64,
    /// The terms as (variable index i, coefficient a_i); an index may repeat (the entries add).
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    /// The constant expression `c`.
    pub fn constant(c: f64) -> Affine {
        Affine {
            constant: c,
            terms: Vec::new(),
        }
    }

    /// The single term `a · x_i`.
    pub fn var(i: usize, a: f64) -> Affine {
        Affine {
            constant: 0.0,
            terms: vec![(i, a)],
        }
    }

    /// Adds the term `a · x_i` in place (a zero coefficient is skipped).
    pub fn add(&mut self, i: usize, a: f64) -> &mut Affine {
        if a != 0.0 {
            self.terms.push((i, a));
        }
        self
    }

    /// Builder form of [`Affine::add`]: the expression plus `a · x_i`.
    pub fn with(mut self, i: usize, a: f64) -> Affine {
        self.add(i, a);
        self
    }
}

/// minimize ½ xᵀPx + qᵀx subject to the cone constraints.
#[derive(Clone, Debug)]
pub struct ConicProblem {
    vars: usize,
    quadratic: Vec<(usize, usize, f64)>,
    linear: Vec<f64>,
    rows: Vec<Affine>,
    cones: Vec<SupportedConeT<f64>>,
}

impl ConicProblem {
    /// An empty problem over `vars` variables (zero objective, no constraints).
    pub fn new(vars: usize) -> ConicProblem {
        ConicProblem {
            vars,
            quadratic: Vec::new(),
            linear: vec![0.0; vars],
            rows: Vec::new(),
            cones: Vec::new(),
        }
    }

    /// The number of variables.
    pub fn vars(&self) -> usize {
        self.vars
    }

    /// Appends one variable and returns its index.
    pub fn add_var(&mut self) -> usize {
        self.vars += 1;
        self.linear.push(0.0);
        self.vars - 1
    }

    /// Adds `c · x_i` to the objective.
    pub fn add_linear(&mut self, i: usize, c: f64) {
        self.linear[i] += c;
    }

    /// Adds c · x_i² to the objective.
    pub fn add_square(&mut self, i: usize, c: f64) {
        self.quadratic.push((i, i, 2.0 * c));
    }

    /// Constrains the affine `rows`, in order, to lie in `cone` (one row per cone dimension).
    pub fn add_cone(&mut self, cone: SupportedConeT<f64>, rows: Vec<Affine>) {
        debug_assert_eq!(cone_dim(&cone), rows.len());
        self.cones.push(cone);
        self.rows.extend(rows);
    }

    /// Solves; accepts `Solved` and `AlmostSolved` only.
    pub fn solve(&self, stage: &'static str) -> Result<Vec<f64>> {
        let n = self.vars;
        let (pi, pj, pv) = self.quadratic.iter().fold(
            (Vec::new(), Vec::new(), Vec::new()),
            |(mut i, mut j, mut v), &(a, b, c)| {
                i.push(a.min(b));
                j.push(a.max(b));
                v.push(c);
                (i, j, v)
            },
        );
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        let (ordered, cones) = self.merged();
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::with_capacity(self.rows.len());
        for (r, row) in ordered.into_iter().enumerate() {
            for &(i, a) in &row.terms {
                ai.push(r);
                aj.push(i);
                av.push(-a);
            }
            b.push(row.constant);
        }
        let a = CscMatrix::new_from_triplets(self.rows.len(), n, ai, aj, av);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            .tol_gap_abs(1e-7)
            .tol_gap_rel(1e-7)
            .tol_feas(1e-7)
            .iterative_refinement_enable(false)
            .build()
            .map_err(|e| Error::SolverFailed {
                stage,
                status: SubproblemStatus::Settings(format!("{e:?}")),
            })?;
        let mut solver =
            DefaultSolver::new(&p, &self.linear, &a, &b, &cones, settings).map_err(|e| {
                Error::SolverFailed {
                    stage,
                    status: SubproblemStatus::Setup(e.to_string()),
                }
            })?;
        solver.solve();
        let solution = &solver.solution;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solution.x.clone()),
            status => Err(Error::SolverFailed {
                stage,
                status: SubproblemStatus::Ended {
                    status: format!("{status:?}"),
                    primal_residual: solution.r_prim,
                    dual_residual: solution.r_dual,
                },
            }),
        }
    }
}

impl ConicProblem {
    /// The rows in clarabel's order with the cones merged: every zero-cone row first as one
    /// cone, then every nonnegative row as one cone, then the other cones in their order.
    fn merged(&self) -> (Vec<&Affine>, Vec<SupportedConeT<f64>>) {
        let (mut zero, mut nonneg, mut rest, mut rest_cones) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut rows = self.rows.iter();
        for cone in &self.cones {
            let these = rows.by_ref().take(cone_dim(cone));
            match cone {
                SupportedConeT::ZeroConeT(_) => zero.extend(these),
                SupportedConeT::NonnegativeConeT(_) => nonneg.extend(these),
                _ => {
                    rest.extend(these);
                    rest_cones.push(cone.clone());
                }
            }
        }
        let mut cones = Vec::with_capacity(rest_cones.len() + 2);
        if !zero.is_empty() {
            cones.push(SupportedConeT::ZeroConeT(zero.len()));
        }
        if !nonneg.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(nonneg.len()));
        }
        cones.extend(rest_cones);
        zero.extend(nonneg);
        zero.extend(rest);
        (zero, cones)
    }
}

fn cone_dim(cone: &SupportedConeT<f64>) -> usize {
    match cone {
        SupportedConeT::ZeroConeT(n)
        | SupportedConeT::NonnegativeConeT(n)
        | SupportedConeT::SecondOrderConeT(n) => *n,
        SupportedConeT::ExponentialConeT() | SupportedConeT::PowerConeT(_) => 3,
        _ => unimplemented!("cone not used by this crate"),
    }
}
