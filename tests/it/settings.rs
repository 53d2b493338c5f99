//! Solve settings as data: `SolveOptions` deserializes from a partial table with its own
//! defaults for the rest and refuses unknown keys; the progress callback can stop a solve;
//! the status and the blocks keep their written names.

use std::ops::ControlFlow;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::{PhaseMethod, PhaseSettings};
use irs_uav::model::feasibility;
use irs_uav::solve::{Block, Status, solve_with_progress};
use irs_uav::{Scenario, SolveOptions};

#[test]
fn a_partial_table_keeps_every_other_default() {
    let given: SolveOptions =
        toml::from_str("max_iterations = 7\n[phase]\nmethod = \"family\"\n").unwrap();
    let expected = SolveOptions {
        max_iterations: 7,
        phase: PhaseSettings {
            method: PhaseMethod::Family,
            ..PhaseSettings::default()
        },
        ..SolveOptions::default()
    };
    assert_eq!(given, expected);
    let empty: SolveOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(empty, SolveOptions::default());
}

#[test]
fn unknown_keys_and_bad_names_are_refused_by_name() {
    let e = toml::from_str::<SolveOptions>("max_iteration = 7").unwrap_err();
    assert!(e.to_string().contains("max_iteration"), "{e}");
    // The baseline is chosen by each front end's own flag, not in the table.
    let e = toml::from_str::<SolveOptions>("baseline = \"straight\"").unwrap_err();
    assert!(e.to_string().contains("baseline"), "{e}");
    let e = toml::from_str::<SolveOptions>("[phase]\nmethod = \"newton\"").unwrap_err();
    assert!(
        e.to_string()
            .contains("`phase_method` = newton: allowed auto, plain, adaptive or family"),
        "{e}"
    );
}

#[test]
fn the_progress_callback_can_stop_a_solve() {
    let scenario = Scenario::preset("paper-b").unwrap();
    let mut seen = Vec::new();
    let solution = solve_with_progress(
        &scenario,
        &CpuKernels::new(),
        &SolveOptions::default(),
        Box::new(|r| {
            seen.push(r.iteration);
            if r.iteration == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        }),
    )
    .unwrap();
    assert_eq!(seen, [0, 1, 2]);
    assert_eq!(solution.status, Status::Stopped);
    assert_eq!(solution.history.len(), 3, "no closing pass after a stop");
    assert_eq!(solution.history[0].accepted, [Block::Initial]);
    feasibility::check(&scenario, &solution.design).unwrap();
    // Stopped at 0: the initial design, returned as it is.
    let solution = solve_with_progress(
        &scenario,
        &CpuKernels::new(),
        &SolveOptions::default(),
        Box::new(|_| ControlFlow::Break(())),
    )
    .unwrap();
    assert_eq!(
        (solution.status, solution.history.len()),
        (Status::Stopped, 1)
    );
}

#[test]
fn statuses_and_blocks_keep_their_written_names() {
    let failed = Status::Failed {
        block: Block::Trajectory,
        source: std::sync::Arc::new(irs_uav::Error::NotFinite {
            stage: "trajectory",
            what: "x".into(),
        }),
    };
    let json = serde_json::to_value(&failed).unwrap();
    assert_eq!(json["kind"], "failed");
    assert_eq!(
        json["message"],
        failed.to_string().trim_start_matches("failed: ")
    );
    assert_eq!(
        serde_json::to_value(Status::IterationLimit).unwrap(),
        serde_json::json!({"kind": "iteration-limit"})
    );
    assert_eq!(
        serde_json::to_value(Block::RobustPhases).unwrap(),
        "robust-phases"
    );
    assert_eq!(Block::NAMES.len(), Block::ALL.len());
}
