//! The tables behind each figure and `REPORT.md`: the paper's claims checked one by one.

use crate::output::table::Table;
use std::fmt::Write;

use super::figure::{Figure, PointResult, Results, curve_name};
use crate::scenario::IrsChannel;

fn label(r: &PointResult) -> String {
    format!(
        "setup ({}) {}{}",
        r.setup,
        if r.irs { "with IRS" } else { "w/o IRS" },
        if r.irs && r.channel == IrsChannel::NearField {
            ", exact model"
        } else {
            ""
        }
    )
}

/// fig2_trajectories.csv: design, waypoint index, x, y.
pub fn trajectories_csv(res: &[PointResult]) -> String {
    let mut out = Table::new(["setup", "curve", "n", "x_m", "y_m"]);
    for r in res {
        for (n, q) in r.trajectory.iter().enumerate() {
            out.row([
                r.setup.to_string(),
                curve_name(r.irs).to_string(),
                n.to_string(),
                format!("{:.6}", q[0]),
                format!("{:.6}", q[1]),
            ]);
        }
    }
    out.into_text()
}

/// convergence.csv: EE per AO iteration of the four default designs.
pub fn convergence_csv(res: &[PointResult]) -> String {
    let mut out = Table::new(["setup", "curve", "iteration", "ee_bits_per_j"]);
    for r in res {
        for (i, ee) in r.history_ee.iter().enumerate() {
            out.row([
                r.setup.to_string(),
                curve_name(r.irs).to_string(),
                i.to_string(),
                format!("{ee:.6}"),
            ]);
        }
    }
    out.into_text()
}

/// A point's status column: `ok`, or `failed: ` and its error.
fn status_cell(r: &PointResult) -> String {
    match &r.error {
        None => "ok".to_string(),
        Some(e) => format!("failed: {e}"),
    }
}

/// One row per sweep point; failed points keep their row, with the error.
pub fn sweep_csv(res: &[PointResult], x_name: &str) -> String {
    let mut out = Table::new([
        "setup",
        "curve",
        x_name,
        "ee_bits_per_j",
        "throughput_bits",
        "energy_j",
        "flight_length_m",
        "exact_model_ee_bits_per_j",
        "status",
    ]);
    for r in res {
        let fixed = [
            r.energy_efficiency_bits_per_j,
            r.throughput_bits,
            r.energy_j,
            r.flight_length_m,
            r.exact_ee_bits_per_j,
        ]
        .map(|v| format!("{v:.6}"));
        let mut row = vec![r.setup.to_string(), r.curve().to_string(), r.x.to_string()];
        row.extend(fixed);
        row.push(status_cell(r));
        out.row(row);
    }
    out.into_text()
}

/// The robust figure's points as CSV: setup, design (its objective), R, the nominal EE and
/// the out-of-sample mean and 5th percentile, in bit/J.
pub fn robust_csv(res: &[PointResult]) -> String {
    let mut out = Table::new([
        "setup",
        "objective",
        "jammer_position_error_m",
        "nominal_ee_bits_per_j",
        "jammer_error_mean_bits_per_j",
        "jammer_error_p5_bits_per_j",
        "status",
    ]);
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    for r in res {
        let fixed = [
            r.energy_efficiency_bits_per_j,
            nan(r.jammer_error_mean_bits_per_j),
            nan(r.jammer_error_p5_bits_per_j),
        ]
        .map(|v| format!("{v:.6}"));
        let mut row = vec![
            r.setup.to_string(),
            r.objective.to_string(),
            r.x.to_string(),
        ];
        row.extend(fixed);
        row.push(status_cell(r));
        out.row(row);
    }
    out.into_text()
}

/// The (x, EE) points of one far-field curve, in x order, failures left out.
pub fn curve(res: &[PointResult], setup: char, irs: bool) -> Vec<(f64, f64)> {
    curve_in(res, setup, irs, IrsChannel::FarField)
}

/// The (x, EE) points of one curve solved in `channel`, in x order, failures left out.
pub fn curve_in(
    res: &[PointResult],
    setup: char,
    irs: bool,
    channel: IrsChannel,
) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = res
        .iter()
        .filter(|r| r.setup == setup && r.irs == irs && r.channel == channel && r.ok())
        .filter(|r| !r.ideal_design)
        .map(|r| (r.x, r.energy_efficiency_bits_per_j))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

fn find(res: &[PointResult], setup: char, irs: bool, x: f64) -> Option<&PointResult> {
    find_in(res, setup, irs, IrsChannel::FarField, x)
}

fn find_in(
    res: &[PointResult],
    setup: char,
    irs: bool,
    channel: IrsChannel,
    x: f64,
) -> Option<&PointResult> {
    res.iter().find(|r| {
        r.setup == setup
            && r.irs == irs
            && r.channel == channel
            && r.x == x
            && !r.ideal_design
            && r.ok()
    })
}

/// The x at which a curve first reaches `target` (linear interpolation), if it does.
pub fn crossing(curve: &[(f64, f64)], target: f64) -> Option<f64> {
    if let Some(&(x0, y0)) = curve.first()
        && y0 >= target
    {
        return (y0 == target).then_some(x0);
    }
    curve.windows(2).find_map(|w| {
        let ((xa, ya), (xb, yb)) = (w[0], w[1]);
        (ya < target && yb >= target).then(|| xa + (target - ya) / (yb - ya) * (xb - xa))
    })
}

fn verdict(ok: bool) -> &'static str {
    if ok { "**holds**" } else { "**does not hold**" }
}

fn kbit(x: f64) -> String {
    format!("{:.3}", x / 1e3)
}

/// Largest distance of a trajectory from the straight segment between its endpoints.
pub fn deviation_from_straight_m(traj: &[[f64; 3]]) -> f64 {
    let (Some(a), Some(b)) = (traj.first(), traj.last()) else {
        return 0.0;
    };
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy).max(f64::MIN_POSITIVE);
    traj.iter()
        .map(|q| ((q[0] - a[0]) * dy - (q[1] - a[1]) * dx).abs() / len)
        .fold(0.0, f64::max)
}

fn sweep_table(out: &mut String, res: &[PointResult], x_label: &str) {
    let _ = writeln!(
        out,
        "| {x_label} | design | EE (kbit/J) | throughput (Mbit) | energy (J) | status |\n|---|---|---|---|---|---|"
    );
    for r in res.iter().filter(|r| r.channel == IrsChannel::FarField) {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.3} | {:.1} | {} |",
            r.x,
            label(r),
            kbit(r.energy_efficiency_bits_per_j),
            r.throughput_bits / 1e6,
            r.energy_j,
            r.error
                .as_deref()
                .map_or("ok".to_string(), |e| format!("failed: {e}"))
        );
    }
    out.push('\n');
}

/// Checks `claim` at every x of a sweep; returns (holding, total) over the points present.
fn count<F: Fn(f64) -> Option<bool>>(xs: &[f64], claim: F) -> (usize, usize) {
    let checked: Vec<bool> = xs.iter().filter_map(|&x| claim(x)).collect();
    (checked.iter().filter(|&&b| b).count(), checked.len())
}

fn xs(res: &[PointResult]) -> Vec<f64> {
    let mut v: Vec<f64> = res.iter().map(|r| r.x).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn orderings(out: &mut String, res: &[PointResult], what: &str) {
    let x = xs(res);
    let ee = |s, i, x| find(res, s, i, x).map(|r| r.energy_efficiency_bits_per_j);
    // (claim, the design that should be above, the design it should beat)
    let claims = [
        (
            "with IRS beats w/o IRS in setup (a)",
            ('a', true),
            ('a', false),
        ),
        (
            "with IRS beats w/o IRS in setup (b)",
            ('b', true),
            ('b', false),
        ),
        (
            "with IRS, setup (b) beats setup (a)",
            ('b', true),
            ('a', true),
        ),
        (
            "w/o IRS, setup (a) beats setup (b)",
            ('a', false),
            ('b', false),
        ),
    ];
    for (name, (s1, i1), (s2, i2)) in claims {
        let (yes, total) = count(&x, |x| Some(ee(s1, i1, x)? > ee(s2, i2, x)?));
        let _ = writeln!(
            out,
            "- {name} at every {what}: {} ({yes} of {total} points)",
            verdict(yes == total && total > 0)
        );
    }
}

/// The w/o-IRS point of `setup` at `x`, or its only one (Fig. 4 has one reference level).
fn without_irs(res: &[PointResult], setup: char, x: f64) -> Option<&PointResult> {
    let all: Vec<&PointResult> = res
        .iter()
        .filter(|r| r.setup == setup && !r.irs && r.ok())
        .collect();
    match all.as_slice() {
        [only] => Some(*only),
        _ => all.into_iter().find(|r| r.x == x),
    }
}

fn percent_range(values: &[f64]) -> String {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if values.is_empty() {
        "no points".into()
    } else if (hi - lo).abs() < 0.05 {
        format!("{lo:.1} %")
    } else {
        format!("{lo:.1} % to {hi:.1} %")
    }
}

/// The four EE cells (kbit/J) of one setup at one x: the far-field design in the far-field
/// and in the exact model, the design optimized on the exact model, and w/o IRS.
fn model_cells(res: &[PointResult], setup: char, x: f64) -> String {
    let far = find_in(res, setup, true, IrsChannel::FarField, x);
    let near = find_in(res, setup, true, IrsChannel::NearField, x);
    [
        far.map(|r| r.energy_efficiency_bits_per_j),
        far.map(|r| r.exact_ee_bits_per_j),
        near.map(|r| r.energy_efficiency_bits_per_j),
        without_irs(res, setup, x).map(|r| r.energy_efficiency_bits_per_j),
    ]
    .map(|v| v.map_or("–".to_string(), kbit))
    .join(" | ")
}

/// The sweep in the exact (near-field) model: a table of the far-field design in both
/// models and of the design optimized on the exact model, and the paper's orderings
/// re-checked with the exact model's designs.
fn exact_section(out: &mut String, res: &[PointResult], x_label: &str, what: &str, image: &str) {
    use IrsChannel::{FarField, NearField};
    let _ = writeln!(
        out,
        "### In the exact (near-field) IRS model\n\n![{image}]({image}.png)\n\n\
         Per setup: the far-field design as the far-field model scores it, the same design \
         evaluated in the exact model (`irs-uav evaluate --set irs_channel=near-field`), and \
         the design optimized on the exact model (`--set irs_channel=near-field`). Without an \
         IRS the two models are the same. EE in kbit/J.\n\n\
         | {x_label} | setup | far-field design, far-field model | far-field design, exact model | optimized on the exact model | w/o IRS |\n|---|---|---|---|---|---|"
    );
    let x: Vec<f64> = xs(&res.iter().filter(|r| r.irs).cloned().collect::<Vec<_>>());
    let mut loss = vec![Vec::new(), Vec::new()];
    let mut recovered = loss.clone();
    let mut overstated = loss.clone();
    for &xv in &x {
        for (i, setup) in ['a', 'b'].into_iter().enumerate() {
            let far = find_in(res, setup, true, FarField, xv);
            let near = find_in(res, setup, true, NearField, xv);
            let _ = writeln!(
                out,
                "| {xv} | ({setup}) | {} |",
                model_cells(res, setup, xv)
            );
            if let (Some(f), Some(n)) = (far, near) {
                loss[i]
                    .push(100.0 * (1.0 - f.exact_ee_bits_per_j / f.energy_efficiency_bits_per_j));
                recovered[i]
                    .push(100.0 * (n.energy_efficiency_bits_per_j / f.exact_ee_bits_per_j - 1.0));
                overstated[i].push(
                    100.0 * (f.energy_efficiency_bits_per_j / n.energy_efficiency_bits_per_j - 1.0),
                );
            }
        }
    }
    out.push('\n');
    for (i, setup) in ['a', 'b'].into_iter().enumerate() {
        let _ = writeln!(
            out,
            "- Setup ({setup}): the far-field design is worth {} less in the exact model than \
             the far-field model says; the design optimized on the exact model is {} above \
             it there; the far-field model's EE is {} above the exact model's optimum.",
            percent_range(&loss[i]),
            percent_range(&recovered[i]),
            percent_range(&overstated[i])
        );
    }
    let exact_ee =
        |s, x| find_in(res, s, true, NearField, x).map(|r| r.energy_efficiency_bits_per_j);
    let without = |s, x| without_irs(res, s, x).map(|r| r.energy_efficiency_bits_per_j);
    for setup in ['a', 'b'] {
        let (yes, total) = count(&x, |x| Some(exact_ee(setup, x)? > without(setup, x)?));
        if total > 0 {
            let _ = writeln!(
                out,
                "- Exact model: with IRS beats w/o IRS in setup ({setup}) at every {what}: {} ({yes} of {total} points)",
                verdict(yes == total)
            );
        }
    }
    let (yes, total) = count(&x, |x| Some(exact_ee('b', x)? > exact_ee('a', x)?));
    let _ = writeln!(
        out,
        "- Exact model: with IRS, setup (b) beats setup (a) at every {what}: {} ({yes} of {total} points)",
        verdict(yes == total && total > 0)
    );
    out.push('\n');
}

/// The exact model in brief: the paper's default point in both models, and the paper's
/// orderings counted over every point of Figs. 3–5 with the exact model's designs.
fn exact_summary(out: &mut String, results: &Results) {
    let sweeps: Vec<&Vec<PointResult>> = [Figure::Fig3, Figure::Fig4, Figure::Fig5]
        .iter()
        .filter_map(|f| results.get(f))
        .collect();
    if sweeps.is_empty() {
        return;
    }
    out.push_str(
        "## The exact (near-field) IRS model in brief\n\n\
         The paper models every IRS link as a plane wave; the tool also solves the exact \
         model (`irs_channel = \"near-field\"`, docs/model.md), where each element has its own \
         distance to the node. The devices sit 7–15 m and setup (b)'s jammer 5.8 m from the \
         1.5 m × 1.0 m array, inside its far-field distance (about 32 m).\n\n",
    );
    if let Some(fig3) = results.get(&Figure::Fig3) {
        exact_default_point(out, fig3);
    }
    exact_claims(out, &sweeps);
}

/// The paper's default point (p_j = 30 dBm, M = 150) of Fig. 3 in both models, and
/// setup (b) over setup (a) in each.
fn exact_default_point(out: &mut String, fig3: &[PointResult]) {
    use IrsChannel::{FarField, NearField};
    let _ = writeln!(
        out,
        "At the paper's default point (p_j = 30 dBm, M = 150), EE in kbit/J:\n\n\
         | setup | far-field design, far-field model | far-field design, exact model | optimized on the exact model | w/o IRS |\n|---|---|---|---|---|"
    );
    let mut with_irs = [(0.0, 0.0); 2];
    for (i, setup) in ['a', 'b'].into_iter().enumerate() {
        let far = find_in(fig3, setup, true, FarField, 30.0);
        let near = find_in(fig3, setup, true, NearField, 30.0);
        let _ = writeln!(out, "| ({setup}) | {} |", model_cells(fig3, setup, 30.0));
        with_irs[i] = (
            far.map_or(f64::NAN, |r| r.energy_efficiency_bits_per_j),
            near.map_or(f64::NAN, |r| r.energy_efficiency_bits_per_j),
        );
    }
    let _ = writeln!(
        out,
        "\n- Setup (b) over setup (a), with IRS: {:.2}× in the far-field model, {:.2}× in \
         the exact model.",
        with_irs[1].0 / with_irs[0].0,
        with_irs[1].1 / with_irs[0].1
    );
}

/// The paper's orderings over every point of `sweeps` (Figs. 3–5) with the exact model's
/// designs, whether a far-field design keeps its EE there, and the verdict in plain words.
fn exact_claims(out: &mut String, sweeps: &[&Vec<PointResult>]) {
    use IrsChannel::NearField;
    let tally = |claim: &dyn Fn(&[PointResult], f64) -> Option<bool>| {
        sweeps.iter().fold((0, 0), |(yes, total), res| {
            let (y, t) = count(&xs(res), |x| claim(res, x));
            (yes + y, total + t)
        })
    };
    let exact_ee = |res: &[PointResult], s, x| {
        find_in(res, s, true, NearField, x).map(|r| r.energy_efficiency_bits_per_j)
    };
    let far_ee =
        |res: &[PointResult], s, x| find(res, s, true, x).map(|r| r.energy_efficiency_bits_per_j);
    let without =
        |res: &[PointResult], s, x| without_irs(res, s, x).map(|r| r.energy_efficiency_bits_per_j);
    let (mut irs_pays, mut far_design_holds) = (true, true);
    for setup in ['a', 'b'] {
        let (yes, total) =
            tally(&|res, x| Some(exact_ee(res, setup, x)? > without(res, setup, x)?));
        irs_pays &= yes == total && total > 0;
        let _ = writeln!(
            out,
            "- With IRS beats w/o IRS in setup ({setup}), exact model, Figs. 3–5: {} ({yes} of {total} points).",
            verdict(yes == total && total > 0)
        );
        let (yes, total) = tally(&|res, x| {
            let far = find(res, setup, true, x)?;
            Some(far.exact_ee_bits_per_j > 0.9 * far.energy_efficiency_bits_per_j)
        });
        far_design_holds &= yes == total && total > 0;
        let _ = writeln!(
            out,
            "- The far-field design keeps at least 90 % of its predicted EE in the exact model, setup ({setup}): {} ({yes} of {total} points).",
            verdict(yes == total && total > 0)
        );
    }
    let (yes, total) = tally(&|res, x| Some(exact_ee(res, 'b', x)? > exact_ee(res, 'a', x)?));
    let (far_yes, far_total) = tally(&|res, x| Some(far_ee(res, 'b', x)? > far_ee(res, 'a', x)?));
    let b_leads = yes == total && total > 0;
    let _ = writeln!(
        out,
        "- With IRS, setup (b) beats setup (a): exact model {} ({yes} of {total} points), far-field model {far_yes} of {far_total}.\n",
        verdict(b_leads)
    );
    let _ = writeln!(
        out,
        "In plain words: {} {} {} Each figure's section below has the numbers.\n",
        if irs_pays {
            "the IRS still pays in the exact model, in both setups and at every point;"
        } else {
            "in the exact model the IRS does not pay at every point (see the counts above);"
        },
        if b_leads {
            "setup (b) keeps its lead over setup (a) at every point;"
        } else {
            "setup (b) does not lead setup (a) at every point;"
        },
        if far_design_holds {
            "and a far-field design keeps at least 90 % of its EE when scored exactly."
        } else {
            "but a far-field design does not carry over: scored exactly it loses much of its \
             EE, most in setup (b), where the jammer cancellation it was designed for does not \
             happen in the spherical wave from a jammer 5.8 m away. Only designs optimized on the \
             exact model keep the paper's conclusions."
        }
    );
}

fn increasing(curve: &[(f64, f64)]) -> bool {
    curve.windows(2).all(|w| w[1].1 >= w[0].1)
}

/// REPORT.md: every table and claim for the figures present in `results`.
pub fn report(results: &Results, backend: &str) -> String {
    let mut out = format!(
        "# Reproduction report\n\nRecomputed by `irs-uav reproduce` on the paper's scenario \
         (`docs/model.md`). Backend: {backend} (points resumed from an earlier run's cache \
         were solved by that run); every figure is evaluated on the exact f64 model. EE in \
         kbit/J. Each claim of the paper is checked against the numbers below; a mismatch is \
         stated plainly.\n\n",
    );
    exact_summary(&mut out, results);
    if let Some(res) = results.get(&Figure::Fig2) {
        fig2_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::Fig3) {
        fig3_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::Fig4) {
        fig4_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::Fig5) {
        fig5_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::NearField) {
        nearfield_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::PhaseBits) {
        phase_bits_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::Practical) {
        practical_section(&mut out, res);
    }
    if let Some(res) = results.get(&Figure::Robust) {
        robust_section(&mut out, res);
    }
    failed_section(&mut out, results);
    out
}

/// Fig. 2: the trajectories table, the flight-length and straight-flight claims, then the
/// convergence of each solve.
fn fig2_section(out: &mut String, res: &[PointResult]) {
    out.push_str("## Fig. 2: trajectories\n\n![trajectories](fig2_trajectories.png)\n\n");
    out.push_str("| design | EE (kbit/J) | flight length (m) | max distance from the straight line (m) | iterations |\n|---|---|---|---|---|\n");
    for r in res {
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.2} | {} |",
            label(r),
            kbit(r.energy_efficiency_bits_per_j),
            r.flight_length_m,
            deviation_from_straight_m(&r.trajectory),
            r.history_ee.len().saturating_sub(1)
        );
    }
    out.push('\n');
    for setup in ['a', 'b'] {
        if let (Some(w), Some(wo)) = (find(res, setup, true, 0.0), find(res, setup, false, 0.0)) {
            let _ = writeln!(
                out,
                "- Shorter flight path with IRS in setup ({setup}): {} ({:.1} m with IRS, {:.1} m without).",
                verdict(w.flight_length_m < wo.flight_length_m),
                w.flight_length_m,
                wo.flight_length_m
            );
        }
    }
    if let Some(b) = find(res, 'b', true, 0.0) {
        let dev = deviation_from_straight_m(&b.trajectory);
        let _ = writeln!(
            out,
            "- Straight flight in setup (b) with IRS: {} (largest distance from the straight segment {dev:.2} m; within 1 m counts as straight).",
            verdict(dev <= 1.0)
        );
    }
    out.push_str(
        "\nLikely reason for any mismatch on flight length: here the flight time is fixed \
         at T = 20 s and the straight line is 447 m long, so every design flies at least \
         22.4 m/s on average; the propulsion model makes detours costly, and the designs \
         differ from the straight line by a few metres only.\n\n",
    );
    out.push_str("## Convergence\n\n![convergence](convergence.png)\n\n");
    for r in res {
        let _ = writeln!(
            out,
            "- {}: {} iterations, EE {} → {} kbit/J, never decreasing: {}",
            label(r),
            r.history_ee.len().saturating_sub(1),
            kbit(*r.history_ee.first().unwrap_or(&f64::NAN)),
            kbit(*r.history_ee.last().unwrap_or(&f64::NAN)),
            verdict(r.history_ee.windows(2).all(|w| w[1] >= w[0]))
        );
    }
    out.push('\n');
}

/// Fig. 3: the sweep table, the orderings, the energy claim and the exact model.
fn fig3_section(out: &mut String, res: &[PointResult]) {
    out.push_str("## Fig. 3: versus jammer power p_j\n\n![fig3](fig3_jammer_power.png)\n\n");
    sweep_table(out, res, "p_j (dBm)");
    orderings(out, res, "p_j");
    let x = xs(res);
    for setup in ['a', 'b'] {
        let (yes, total) = count(&x, |x| {
            Some(find(res, setup, true, x)?.energy_j < find(res, setup, false, x)?.energy_j)
        });
        let _ = writeln!(
            out,
            "- Lower UAV energy with IRS than w/o IRS in setup ({setup}): {} ({yes} of {total} points)",
            verdict(yes == total && total > 0)
        );
    }
    out.push('\n');
    exact_section(out, res, "p_j (dBm)", "p_j", "fig3_jammer_power_exact");
}

/// Fig. 4: the sweep table, growth with M, setup (b) above (a) and the widening gap, and
/// the exact model.
fn fig4_section(out: &mut String, res: &[PointResult]) {
    out.push_str(
        "## Fig. 4: versus the number of IRS elements M\n\n![fig4](fig4_elements.png)\n\n",
    );
    out.push_str("M = 0 rows are the w/o IRS reference levels.\n\n");
    sweep_table(out, res, "M");
    let (ca, cb) = (curve(res, 'a', true), curve(res, 'b', true));
    let _ = writeln!(
        out,
        "- EE grows with M in setup (a): {}",
        verdict(increasing(&ca))
    );
    let _ = writeln!(
        out,
        "- EE grows with M in setup (b): {}",
        verdict(increasing(&cb))
    );
    let behind: Vec<String> = ca
        .iter()
        .zip(&cb)
        .filter(|(a, b)| b.1 <= a.1)
        .map(|(a, _)| a.0.to_string())
        .collect();
    let _ = writeln!(
        out,
        "- Setup (b) above setup (a) at every M: {}",
        verdict(behind.is_empty())
    );
    if !behind.is_empty() {
        let _ = writeln!(
            out,
            "  - not at M = {}: with so few elements the IRS cannot cancel the jammer that sits 5 m from it, and the local jammer is then the stronger one (as without IRS).",
            behind.join(", ")
        );
    }
    if let (Some(first), Some(last)) = (ca.first().zip(cb.first()), ca.last().zip(cb.last())) {
        let (g0, g1) = (first.1.1 - first.0.1, last.1.1 - last.0.1);
        let _ = writeln!(
            out,
            "- The (b) − (a) gap widens with M: {} ({} kbit/J at M = {}, {} kbit/J at M = {})",
            verdict(g1 > g0),
            kbit(g0),
            first.0.0,
            kbit(g1),
            last.0.0
        );
    }
    out.push('\n');
    exact_section(out, res, "M", "M", "fig4_elements_exact");
}

/// Fig. 5: the sweep table, the orderings, growth with p̄ and its flattening, the device
/// power the IRS saves, and the exact model.
fn fig5_section(out: &mut String, res: &[PointResult]) {
    out.push_str("## Fig. 5: versus average device power p̄\n\n![fig5](fig5_avg_power.png)\n\n");
    sweep_table(out, res, "p̄ (dBm)");
    orderings(out, res, "p̄");
    for setup in ['a', 'b'] {
        for irs in [true, false] {
            let _ = writeln!(
                out,
                "- EE grows with p̄, setup ({setup}) {}: {}",
                curve_name(irs),
                verdict(increasing(&curve(res, setup, irs)))
            );
        }
    }
    let target = 4000.0;
    let paper = crate::scenario::Scenario::paper(crate::scenario::Setup::RemoteJammer);
    let (k, p_max) = (paper.devices(), paper.max_power_dbm);
    let knee = p_max - 10.0 * (k as f64).log10();
    let _ = writeln!(
        out,
        "- Note: every curve flattens above p̄ ≈ {knee:.0} dBm. Each of the K = {k} devices is served in about N/K slots at no more than p_max = {p_max} dBm, so once N p̄ ≥ (N/K) p_max, i.e. p̄ ≥ p_max − 10 log10 K, the average-power budget no longer binds and more of it buys nothing. The paper's curves keep rising up to 26 dBm, so its setting must differ here (a larger p_max, or a schedule that does not share slots evenly)."
    );
    for (setup, claimed) in [('a', 7.0), ('b', 10.0)] {
        let with = crossing(&curve(res, setup, true), target);
        let without = crossing(&curve(res, setup, false), target);
        let line = match (with, without) {
            (Some(w), Some(wo)) => format!(
                "{:.1} dB measured ({w:.1} dBm with IRS, {wo:.1} dBm w/o IRS), paper: {claimed} dB — {}",
                wo - w,
                if (wo - w - claimed).abs() <= 1.5 {
                    "matches within 1.5 dB"
                } else {
                    "**mismatch**"
                }
            ),
            (None, _)
                if curve(res, setup, true)
                    .first()
                    .is_some_and(|p| p.1 >= target) =>
            {
                format!(
                    "with IRS already above 4 kbit/J at the lowest p̄ swept; the saving is more than the sweep can show (paper: {claimed} dB)"
                )
            }
            (w, _) => {
                let top = curve(res, setup, false)
                    .iter()
                    .map(|p| p.1)
                    .fold(0.0, f64::max);
                format!(
                    "w/o IRS never reaches 4 kbit/J (it tops out at {} kbit/J, see the note on the flattening){}; the saving cannot be measured (paper: {claimed} dB) — **mismatch**",
                    kbit(top),
                    w.map_or(String::new(), |w| format!(
                        ", with IRS 4 kbit/J is reached at {w:.1} dBm"
                    ))
                )
            }
        };
        let _ = writeln!(
            out,
            "- Device power saved by the IRS at EE = 4 kbit/J, setup ({setup}): {line}"
        );
    }
    out.push('\n');
    exact_section(out, res, "p̄ (dBm)", "p̄", "fig5_avg_power_exact");
}

/// The large arrays in both IRS models: growth with M, and the exact model.
fn nearfield_section(out: &mut String, res: &[PointResult]) {
    out.push_str(
        "## Beyond the paper: large arrays in the exact model\n\n\
         M = M_x · 10 elements at d = 0.1 m, λ = 0.2 m; an array of M_x = 240 is 24 m \
         wide, so its far-field distance 2D²/λ (D its diagonal) is about 5.8 km and the UAV at 100 m is deep \
         in its near field.\n\n",
    );
    for (setup, channel, name) in [
        ('a', IrsChannel::FarField, "far-field model"),
        ('b', IrsChannel::FarField, "far-field model"),
        ('a', IrsChannel::NearField, "exact model"),
        ('b', IrsChannel::NearField, "exact model"),
    ] {
        let _ = writeln!(
            out,
            "- EE grows with M in setup ({setup}), {name}: {}",
            verdict(increasing(&curve_in(res, setup, true, channel)))
        );
    }
    out.push('\n');
    exact_section(out, res, "M", "M", "nearfield_elements");
}

/// The points that failed, with their errors, or "None.".
fn failed_section(out: &mut String, results: &Results) {
    let failed: Vec<String> = results
        .values()
        .flatten()
        .filter_map(|r| r.error.as_ref().map(|e| format!("- {}: {e}", r.key)))
        .collect();
    out.push_str("## Failed points\n\n");
    if failed.is_empty() {
        out.push_str("None.\n");
    } else {
        out.push_str(&failed.join("\n"));
        out.push('\n');
    }
}

/// The b-bit sweep: EE per b and setup, and its share of the continuous-phase EE.
fn phase_bits_section(out: &mut String, res: &[PointResult]) {
    out.push_str(
        "## Beyond the paper: b-bit phase shifters\n\n![phase bits](phase_bits.png)\n\n\
         Each element's phase is one of 2^b levels (`irs_phase_bits`): the MM phases rounded \
         to the grid, then refined element by element (docs/model.md, \"b-bit phase \
         shifters\").\n\n| b | setup (a) | share of continuous | setup (b) | share of continuous |\n|---|---|---|---|---|\n",
    );
    let ee = |setup: char, x: f64| {
        find_in(res, setup, true, IrsChannel::FarField, x).map(|r| r.energy_efficiency_bits_per_j)
    };
    let share = |setup: char, x: f64| match (ee(setup, x), ee(setup, 0.0)) {
        (Some(v), Some(c)) => format!("{:.1} %", 100.0 * v / c),
        _ => "–".into(),
    };
    let cell = |v: Option<f64>| v.map_or("–".into(), kbit);
    for bits in 1..=8 {
        let x = f64::from(bits);
        let _ = writeln!(
            out,
            "| {bits} | {} | {} | {} | {} |",
            cell(ee('a', x)),
            share('a', x),
            cell(ee('b', x)),
            share('b', x)
        );
    }
    let _ = writeln!(
        out,
        "| continuous | {} | 100 % | {} | 100 % |\n",
        cell(ee('a', 0.0)),
        cell(ee('b', 0.0))
    );
    let _ = writeln!(
        out,
        "- EE grows with b in setup (a): {}\n- EE grows with b in setup (b): {}\n",
        verdict(increasing(&bits_curve(res, 'a'))),
        verdict(increasing(&bits_curve(res, 'b')))
    );
}

/// The practical phase-shift model: per β_min and setup, the EE of phases optimized under the
/// law and of ideal-designed phases scored under it, and the gain of the former.
fn practical_section(out: &mut String, res: &[PointResult]) {
    out.push_str(
        "## Beyond the paper: the practical phase-shift model\n\n\
         ![practical amplitude](practical_amplitude.png)\n\n\
         Each element reflects with the amplitude β(θ) = (1 − β_min)((sin(θ − φ) + 1)/2)^α + \
         β_min of its phase shift (Abeywickrama, Zhang, Wu and Yuen), φ = 0.43π and α = 1.6 \
         (`irs_amplitude = \"practical\"`; docs/model.md, \"The practical phase-shift \
         model\"). *Optimized under the law*: the whole design solved under it. *Ideal \
         design*: the design solved for unit-amplitude elements, scored under the law. β_min \
         = 1 is the ideal model.\n\n\
         | β_min | (a) optimized under the law | (a) ideal design | gain | (b) optimized under the law | (b) ideal design | gain |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let ee = |setup: char, x: f64, ideal: bool| {
        res.iter()
            .find(|r| r.setup == setup && r.x == x && r.ideal_design == ideal && r.ok())
            .map(|r| r.energy_efficiency_bits_per_j)
    };
    let mut xs: Vec<f64> = res.iter().map(|r| r.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let cell = |v: Option<f64>| v.map_or("–".into(), kbit);
    let gain = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => format!("{:+.1} %", 100.0 * (a / b - 1.0)),
        _ => "–".into(),
    };
    let mut always = true;
    for &x in &xs {
        let [oa, ia, ob, ib] = [
            ee('a', x, false),
            ee('a', x, true),
            ee('b', x, false),
            ee('b', x, true),
        ];
        for (o, i) in [(oa, ia), (ob, ib)] {
            if let (Some(o), Some(i)) = (o, i) {
                always &= o >= i * (1.0 - 1e-9);
            }
        }
        let _ = writeln!(
            out,
            "| {x} | {} | {} | {} | {} | {} | {} |",
            cell(oa),
            cell(ia),
            gain(oa, ia),
            cell(ob),
            cell(ib),
            gain(ob, ib)
        );
    }
    let _ = writeln!(
        out,
        "\n- Optimizing under the law is never below the ideal design scored under it: {}\n",
        verdict(always)
    );
}

/// The robust figure: a table of each design's nominal EE and out-of-sample mean and 5th
/// percentile at every R, then whether setup (b)'s advantage over (a) survives a
/// realistic error (R ≥ 10 cm), for the best design of each setup at each R.
fn robust_section(out: &mut String, res: &[PointResult]) {
    use crate::scenario::RobustObjective as O;
    out.push_str(
        "## Beyond the paper: robust designs against jammer-position error\n\n\
         ![robust designs](robust.png)\n\n\
         Each jammer lies uniformly within R of its position. The nominal design assumes it \
         exact; the mean- and worst-robust designs maximize the mean and the smallest EE \
         over training draws of the jammer (`robust_objective`, docs/robust.md). Each design \
         is scored on fresh draws (`evaluate --jammer-error-m R`, another seed than the \
         training one). EE in kbit/J: nominal / out-of-sample mean / 5th percentile.\n\n\
         | setup | R (m) | nominal design | mean-robust design | worst-robust design |\n\
         |---|---|---|---|---|\n",
    );
    let find = |setup: char, objective: O, x: f64| {
        res.iter()
            .find(|r| r.setup == setup && r.objective == objective && r.x == x && r.ok())
    };
    let mut radii: Vec<f64> = res.iter().map(|r| r.x).collect();
    radii.sort_by(f64::total_cmp);
    radii.dedup();
    let cell = |r: Option<&PointResult>| match r {
        Some(r) => format!(
            "{} / {} / {}",
            kbit(r.energy_efficiency_bits_per_j),
            r.jammer_error_mean_bits_per_j.map_or("–".into(), kbit),
            r.jammer_error_p5_bits_per_j.map_or("–".into(), kbit)
        ),
        None => "–".into(),
    };
    for setup in ['a', 'b'] {
        for &x in &radii {
            let _ = writeln!(
                out,
                "| ({setup}) | {x} | {} | {} | {} |",
                cell(find(setup, O::Nominal, x)),
                cell(find(setup, O::Mean, x)),
                cell(find(setup, O::Worst, x))
            );
        }
    }
    out.push('\n');
    // The best out-of-sample mean of any design of a setup at R.
    let best = |setup: char, x: f64| {
        [O::Nominal, O::Mean, O::Worst]
            .into_iter()
            .filter_map(|o| find(setup, o, x)?.jammer_error_mean_bits_per_j)
            .fold(f64::NAN, f64::max)
    };
    for &x in &radii {
        let (a, b) = (best('a', x), best('b', x));
        if a.is_finite() && b.is_finite() {
            let _ = writeln!(
                out,
                "- Setup (b)'s advantage over (a) survives a {x} m error (best design's mean EE \
                 out of sample): {} ({} kbit/J in (b), {} kbit/J in (a), ×{:.2}).",
                verdict(b > a),
                kbit(b),
                kbit(a),
                b / a
            );
        }
    }
    out.push('\n');
}

fn bits_curve(res: &[PointResult], setup: char) -> Vec<(f64, f64)> {
    let mut c: Vec<(f64, f64)> = curve_in(res, setup, true, IrsChannel::FarField)
        .into_iter()
        .filter(|p| p.0 >= 1.0)
        .collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    c
}
