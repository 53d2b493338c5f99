//! The fuzz test of the inputs beside the scenario: design files (`evaluate`, `check`), NPY
//! phase headers, study files, `results.json` (`merge`) and `.cache/*.jsonl` lines (`sweep
//! --resume`). Each case mutates a valid input (a value replaced, an array lengthened or cut,
//! a key removed, the text truncated) and hands it to the library, which must answer with a
//! value or an error, never a panic. The fast suite runs a few dozen cases; the heavy suite
//! (`cargo test --release -- --ignored`) runs 10 000 and counts the panics, which must be 0.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::study::{self, Study, StudyOptions};
use irs_uav::{Scenario, SolveOptions};
use proptest::prelude::*;

/// The valid inputs every case starts from, made once.
struct Fixture {
    dir: PathBuf,
    /// A solution.json (N = 10, M = 150) with its phases inline.
    design: serde_json::Value,
    /// The study file, its resolved study and the results.json and cache of its run.
    study_text: String,
    study: Study,
    results: serde_json::Value,
    cache: Vec<serde_json::Value>,
}

const STUDY: &str = "scenario = \"paper-a\"\ndesigns = [\"irs\", \"no-irs\"]\ndrops = 2\n\
                     [region]\nshape = \"disc\"\ncenter = [200.0, 100.0]\nradius_m = 20.0\n\
                     [set]\nslot_s = 2\n[grid]\njammer_power_dbm = [20, 30]\n\
                     [solve]\nmax_iterations = 1\n";

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("irs-uav-input-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = Scenario::preset("paper-a")
            .unwrap()
            .with_overrides(&["slot_s=2"])
            .unwrap();
        let options = SolveOptions {
            max_iterations: 1,
            ..SolveOptions::default()
        };
        let solution = irs_uav::solve(&scenario, &CpuKernels::new(), &options).unwrap();
        std::fs::create_dir_all(dir.join("solved")).unwrap();
        irs_uav::output::write_solution(&dir.join("solved"), &solution).unwrap();
        let read = |p: &Path| std::fs::read_to_string(p).unwrap();
        let design = serde_json::from_str(&read(&dir.join("solved/solution.json"))).unwrap();
        let file = study::file::parse(STUDY, "fuzz").unwrap();
        let study = Study::resolve(file, &dir, "fuzz").unwrap();
        let run = dir.join("run");
        let whole = StudyOptions {
            stop_after: None,
            ..resume_options(&run)
        };
        study::run(&study, &CpuKernels::new(), &whole).unwrap();
        let results = serde_json::from_str(&read(&run.join("results.json"))).unwrap();
        let cache_file = std::fs::read_dir(run.join(".cache"))
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let cache = (read(&cache_file).lines())
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        Fixture {
            dir,
            design,
            study_text: STUDY.into(),
            study,
            results,
            cache,
        }
    })
}

fn resume_options(out: &Path) -> StudyOptions {
    StudyOptions {
        out: out.to_path_buf(),
        resume: true,
        progress: false,
        log_lines: false,
        // Nothing is solved again: the cache is read, checked and used.
        stop_after: Some(0),
        shard: None,
    }
}

/// One change to a JSON value.
#[derive(Clone, Debug)]
enum Change {
    Number(f64),
    Integer(i64),
    Text(String),
    Null,
    EmptyList,
    /// An array's last element repeated, or a number added to it.
    Longer,
    /// An array's last element dropped.
    Shorter,
    Remove,
}

fn change() -> impl Strategy<Value = Change> {
    prop_oneof![
        2 => prop_oneof![
            Just(0.0),
            Just(-1.0),
            Just(1e300),
            Just(-1e300),
            Just(1e-300),
            Just(99.0),
            Just(0.5)
        ]
        .prop_map(Change::Number),
        2 => prop_oneof![Just(-1i64), Just(0), Just(1), Just(99), Just(i64::MAX), Just(1 << 40)]
            .prop_map(Change::Integer),
        1 => "[a-z_ ]{0,8}".prop_map(Change::Text),
        1 => Just(Change::Null),
        1 => Just(Change::EmptyList),
        3 => Just(Change::Longer),
        3 => Just(Change::Shorter),
        2 => Just(Change::Remove),
    ]
}

/// Every node of `value` as a JSON pointer, containers (arrays and objects) listed apart.
fn nodes(value: &serde_json::Value, at: String, leaves: &mut Vec<String>, inner: &mut Vec<String>) {
    match value {
        serde_json::Value::Array(a) => {
            inner.push(at.clone());
            for (i, v) in a.iter().enumerate() {
                nodes(v, format!("{at}/{i}"), leaves, inner);
            }
        }
        serde_json::Value::Object(o) => {
            inner.push(at.clone());
            for (k, v) in o {
                nodes(v, format!("{at}/{k}"), leaves, inner);
            }
        }
        _ => leaves.push(at),
    }
}

/// `value` with each of `changes` applied at the node its selector picks (containers half
/// the time, so that shapes change as often as numbers).
fn mutate(value: &serde_json::Value, changes: &[(u64, bool, Change)]) -> serde_json::Value {
    let mut v = value.clone();
    for (selector, container, change) in changes {
        let (mut leaves, mut inner) = (Vec::new(), Vec::new());
        nodes(&v, String::new(), &mut leaves, &mut inner);
        let pool = if (*container && !inner.is_empty()) || leaves.is_empty() {
            &inner
        } else {
            &leaves
        };
        if pool.is_empty() {
            continue;
        }
        let path = pool[(*selector % pool.len() as u64) as usize].clone();
        let (parent, key) = path.rsplit_once('/').unwrap_or(("", ""));
        let Some(node) = v.pointer_mut(&path) else {
            continue;
        };
        match change {
            Change::Number(x) => *node = (*x).into(),
            Change::Integer(i) => *node = (*i).into(),
            Change::Text(t) => *node = t.clone().into(),
            Change::Null => *node = serde_json::Value::Null,
            Change::EmptyList => *node = serde_json::json!([]),
            Change::Longer => {
                if let Some(a) = node.as_array_mut() {
                    let last = a.last().cloned().unwrap_or(1.0.into());
                    a.push(last);
                }
            }
            Change::Shorter => {
                if let Some(a) = node.as_array_mut() {
                    a.pop();
                }
            }
            Change::Remove => {
                let key = key.to_string();
                match v.pointer_mut(parent) {
                    Some(serde_json::Value::Object(o)) => {
                        o.remove(&key);
                    }
                    Some(serde_json::Value::Array(a)) => {
                        if let Ok(i) = key.parse::<usize>()
                            && i < a.len()
                        {
                            a.remove(i);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    v
}

/// A JSON text made from `value` by `changes`, then cut at `cut` (a fraction; 1 keeps it
/// whole).
fn text(value: &serde_json::Value, changes: &[(u64, bool, Change)], cut: f64) -> String {
    let text = mutate(value, changes).to_string();
    let mut at = ((text.len() as f64) * cut) as usize;
    while !text.is_char_boundary(at.min(text.len())) {
        at -= 1;
    }
    text[..at.min(text.len())].to_string()
}

fn changes() -> impl Strategy<Value = Vec<(u64, bool, Change)>> {
    prop::collection::vec((any::<u64>(), any::<bool>(), change()), 0..4)
}

fn cut() -> impl Strategy<Value = f64> {
    prop_oneof![6 => Just(1.0), 1 => 0.0..1.0]
}

/// One fuzzed input.
#[derive(Clone, Debug)]
enum Case {
    Design(Vec<(u64, bool, Change)>, f64),
    Npy {
        descr: String,
        fortran: String,
        shape: String,
        data: usize,
        header_len: Option<u16>,
    },
    Study(Vec<(usize, String)>, Option<(usize, usize)>),
    Results(Vec<(u64, bool, Change)>, f64),
    Cache(Vec<(u64, bool, Change)>, f64),
}

fn dimension() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (0u64..200).prop_map(|d| d.to_string()),
        1 => prop_oneof![
            Just("18446744073709551615".to_string()),
            Just("9223372036854775848".to_string()),
            Just("10000000000000".to_string()),
            Just("-1".to_string()),
            Just("x".to_string()),
        ],
    ]
}

/// The study file's lines with some values replaced: keys and values a user might write.
fn study_changes() -> impl Strategy<Value = Vec<(usize, String)>> {
    let value = prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e300".to_string()),
        Just("nan".to_string()),
        Just("[]".to_string()),
        Just("[1, 2, 3]".to_string()),
        Just("\"disc\"".to_string()),
        Just("\"paper-b\"".to_string()),
        Just("[\"irs\", \"irs\"]".to_string()),
        Just("[\"straight\", \"random-phases\", \"irs-near-field\"]".to_string()),
        Just("{ x = 1 }".to_string()),
        Just("18446744073709551615".to_string()),
        Just("[[1, 2], [3]]".to_string()),
        Just("100000".to_string()),
    ];
    prop::collection::vec((0usize..32, value), 0..4)
}

fn case() -> impl Strategy<Value = Case> {
    prop_oneof![
        3 => (changes(), cut()).prop_map(|(c, t)| Case::Design(c, t)),
        2 => (
            prop_oneof![
                Just("<f8"), Just(">f8"), Just("<f4"), Just("<i8"), Just("|u1"), Just("<c16"),
                Just("f8"), Just("")
            ],
            prop_oneof![Just("False"), Just("True"), Just("1"), Just("'no'")],
            prop::collection::vec(dimension(), 0..4),
            0usize..20_000,
            prop::option::of(any::<u16>()),
        )
            .prop_map(|(descr, fortran, dims, data, header_len)| Case::Npy {
                descr: descr.into(),
                fortran: fortran.into(),
                shape: match dims.len() {
                    1 => format!("({},)", dims[0]),
                    _ => format!("({})", dims.join(", ")),
                },
                data,
                header_len,
            }),
        2 => (study_changes(), prop::option::of((1usize..5, 1usize..5)))
            .prop_map(|(c, s)| Case::Study(c, s)),
        2 => (changes(), cut()).prop_map(|(c, t)| Case::Results(c, t)),
        2 => (changes(), cut()).prop_map(|(c, t)| Case::Cache(c, t)),
    ]
}

/// A directory of its own for one case (the cases of one run are numbered).
fn case_dir() -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = fixture().dir.join(format!("case-{n}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An NPY file of version 1.0 with the given header fields and `data` zero bytes.
fn npy_bytes(descr: &str, fortran: &str, shape: &str, data: usize, len: Option<u16>) -> Vec<u8> {
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend(len.unwrap_or(dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out.extend(std::iter::repeat_n(0u8, data));
    out
}

/// Runs one case through the library; true if the input was accepted.
fn exercise(case: &Case) -> bool {
    let fx = fixture();
    let dir = case_dir();
    let accepted = match case {
        Case::Design(changes, cut) => {
            let path = dir.join("solution.json");
            std::fs::write(&path, text(&fx.design, changes, *cut)).unwrap();
            design_case(&path)
        }
        Case::Npy {
            descr,
            fortran,
            shape,
            data,
            header_len,
        } => {
            let path = dir.join("phases.npy");
            std::fs::write(&path, npy_bytes(descr, fortran, shape, *data, *header_len)).unwrap();
            irs_uav::output::read_phases_npy(&path).is_ok()
        }
        Case::Study(changes, shard) => {
            let mut lines: Vec<String> = fx.study_text.lines().map(String::from).collect();
            for (i, value) in changes {
                let i = i % lines.len();
                if let Some((key, _)) = lines[i].split_once(" = ") {
                    lines[i] = format!("{key} = {value}");
                }
            }
            let shard = shard.map(|(i, n)| study::Shard {
                index: i.min(n),
                count: n,
            });
            study::file::parse(&lines.join("\n"), "fuzz")
                .and_then(|f| Study::resolve_shard(f, &fx.dir, "fuzz", shard))
                .is_ok_and(|s| s.shard_units(shard).len() <= s.unit_count())
        }
        Case::Results(changes, cut) => {
            std::fs::write(dir.join("results.json"), text(&fx.results, changes, *cut)).unwrap();
            match study::shard::combine(std::slice::from_ref(&dir)) {
                Ok(results) => {
                    // Everything written from the results indexes into them.
                    let _ = study::output::sweep_csv(&results);
                    let _ = study::output::summary_csv(&results);
                    let _ = study::output::drops_csv(&results);
                    true
                }
                Err(_) => false,
            }
        }
        Case::Cache(changes, cut) => {
            let cache = dir
                .join(".cache")
                .join(format!("study-{}.jsonl", fx.study.hash));
            std::fs::create_dir_all(cache.parent().unwrap()).unwrap();
            let lines: Vec<String> = (fx.cache.iter())
                .enumerate()
                .map(|(i, row)| {
                    // The changes fall on the first line; the others stay as written.
                    if i == 0 {
                        text(row, changes, *cut)
                    } else {
                        row.to_string()
                    }
                })
                .collect();
            std::fs::write(&cache, lines.join("\n") + "\n").unwrap();
            study::run(&fx.study, &CpuKernels::new(), &resume_options(&dir)).is_ok()
        }
    };
    let _ = std::fs::remove_dir_all(&dir);
    accepted
}

/// A design file through `evaluate`'s reading and scoring, and `check` when it scores.
fn design_case(path: &Path) -> bool {
    let Ok(file) = irs_uav::evaluate::read_design(path) else {
        return false;
    };
    let Ok(solution) = irs_uav::evaluate::evaluate(&file.scenario, file.design, file.baseline)
    else {
        return false;
    };
    let settings = irs_uav::check::CheckSettings {
        steps_m: vec![2.0],
        ..Default::default()
    };
    if let Ok(report) = irs_uav::check::check(
        &file.scenario,
        &solution.design,
        &CpuKernels::new(),
        &settings,
    ) {
        // The report holds no number JSON cannot write.
        let json = serde_json::to_string(&report).unwrap();
        assert!(!json.contains("null"), "{json}");
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    /// Fuzzed design files, NPY headers, study files, results.json and cache lines: a value
    /// or an error, never a panic.
    #[test]
    fn fuzzed_inputs_never_panic(case in case()) {
        exercise(&case);
    }
}

/// The long variant: 10 000 cases (IRS_UAV_FUZZ_CASES and IRS_UAV_FUZZ_SEED change how many
/// and which); every panic is caught and counted, and the count must be 0.
#[test]
#[ignore = "long: 10 000 fuzzed inputs"]
fn ten_thousand_fuzzed_inputs() {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let env = |name: &str, default: u64| {
        (std::env::var(name).ok())
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let cases = env("IRS_UAV_FUZZ_CASES", 10_000) as u32;
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&env("IRS_UAV_FUZZ_SEED", 1).to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    fixture();
    let started = std::time::Instant::now();
    let panics = std::sync::Mutex::new(Vec::new());
    let accepted = std::sync::atomic::AtomicUsize::new(0);
    runner
        .run(&case(), |case| {
            match std::panic::catch_unwind(|| exercise(&case)) {
                Ok(true) => {
                    accepted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                Ok(false) => {}
                Err(_) => panics.lock().unwrap().push(format!("{case:?}")),
            }
            Ok(())
        })
        .unwrap();
    let panics = panics.into_inner().unwrap();
    let accepted = accepted.into_inner();
    eprintln!(
        "{cases} fuzzed inputs in {:.1} s: {accepted} accepted, {} refused, {} panics",
        started.elapsed().as_secs_f64(),
        cases as usize - accepted - panics.len(),
        panics.len()
    );
    assert!(panics.is_empty(), "panics: {panics:#?}");
}
