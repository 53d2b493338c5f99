//! The library's layering, read from its source: imports point down. Every `crate::…` and
//! `super::…` path in `src/` (intra-doc links included, since they name a module too) and
//! every use of a child module by its parent is an edge from one file to another; no two
//! files may reach each other that way, and no top-level module may name one of a higher
//! layer. The layers, top to bottom:
//! studies (`study`, `reproduce`, `bench`) → commands (`evaluate`, `check`) → `output` →
//! `solve` → `backend` → `model` → `scenario` → leaves (`error`, `geometry`, `atomic`, `plot`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Each top-level module's layer: a module may name only modules of a lower layer, or
/// others of its own.
const LAYERS: &[&[&str]] = &[
    &["study", "reproduce", "bench"],
    &["evaluate", "check"],
    &["output"],
    &["solve"],
    &["backend"],
    &["model"],
    &["scenario"],
    &["error", "geometry", "atomic", "plot"],
];

type Module = Vec<String>;

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module a file under `src/` holds (`src/a/b.rs` and `src/a/b/mod.rs` are `a::b`).
fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Module = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

/// The path segments after each occurrence of `prefix` (`crate::`, `super::`) in `text`,
/// with the groups of a `use …::{a::b, c}` expanded into one path each.
fn paths_after(text: &str, prefix: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find(prefix) {
        let before = rest[..at].chars().next_back();
        let start = at + prefix.len();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            rest = &rest[start..];
            continue;
        }
        let mut supers = 1;
        let mut tail = &rest[start..];
        while let Some(t) = tail.strip_prefix("super::") {
            supers += 1;
            tail = t;
        }
        for path in expand(tail) {
            out.push((supers, path));
        }
        rest = &rest[start..];
    }
    out
}

/// The paths a `use` tail names: `a::b::c`, or `a::{b, c::d}` as `a::b` and `a::c::d`.
fn expand(tail: &str) -> Vec<Vec<String>> {
    let mut head = Vec::new();
    let mut rest = tail;
    loop {
        let ident: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if ident.is_empty() {
            if let Some(group) = rest.strip_prefix('{') {
                let end = matching_brace(group);
                let mut paths = Vec::new();
                for item in split_top(&group[..end]) {
                    for p in expand(item.trim()) {
                        let mut full = head.clone();
                        full.extend(p);
                        paths.push(full);
                    }
                }
                return paths;
            }
            return vec![head];
        }
        rest = &rest[ident.len()..];
        head.push(ident);
        match rest.strip_prefix("::") {
            Some(r) => rest = r,
            None => return vec![head],
        }
    }
}

fn matching_brace(text: &str) -> usize {
    let mut depth = 0;
    for (i, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => return i,
            '}' => depth -= 1,
            _ => {}
        }
    }
    text.len()
}

fn split_top(text: &str) -> Vec<&str> {
    let (mut depth, mut start, mut out) = (0, 0, Vec::new());
    for (i, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&text[start..]);
    out
}

/// The longest prefix of `path` that is a module of the crate.
fn resolve(modules: &BTreeSet<Module>, path: &[String]) -> Option<Module> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|m| modules.contains(m))
}

/// Every edge from one module (file) to another that the source names.
fn edges() -> BTreeMap<Module, BTreeSet<Module>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    // The binary (main.rs and its cli.rs) is the front end, above every layer.
    files.retain(|f| f != &src.join("main.rs") && f != &src.join("cli.rs"));
    // A file's unit tests (from its `#[cfg(test)]` on, by convention its last item) are an
    // inline child module whose `super::` is the file itself: not an import of the file.
    let texts: BTreeMap<Module, String> = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("").to_string();
            (module_of(&src, f), code)
        })
        .collect();
    let modules: BTreeSet<Module> = texts.keys().cloned().collect();
    let mut edges: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    for (me, text) in &texts {
        let mut add = |target: Option<Module>| {
            if let Some(t) = target.filter(|t| t != me) {
                edges.entry(me.clone()).or_default().insert(t);
            }
        };
        for (_, path) in paths_after(text, "crate::") {
            add(resolve(&modules, &path));
        }
        for (supers, path) in paths_after(text, "super::") {
            // In `a/b.rs` (module a::b), `super::` is `a`; in `a/b/mod.rs` it is `a` too.
            let Some(base) = me.len().checked_sub(supers) else {
                continue;
            };
            let mut full = me[..base].to_vec();
            full.extend(path);
            add(resolve(&modules, &full));
        }
        // A parent's use of a child module by its bare name (not its declaration, not a
        // re-export).
        for child in modules
            .iter()
            .filter(|m| m.len() == me.len() + 1 && m[..me.len()] == me[..])
        {
            let name = format!("{}::", child.last().unwrap());
            let used = text.lines().any(|line| {
                let l = line.trim_start();
                !l.starts_with("pub use ")
                    && !l.starts_with("use ")
                    && !l.starts_with("//")
                    && l.match_indices(&name).any(|(i, _)| {
                        !l[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':')
                    })
            });
            if used {
                edges.entry(me.clone()).or_default().insert(child.clone());
            }
        }
    }
    edges
}

#[test]
fn no_two_files_import_each_other() {
    let edges = edges();
    let mut cycles = Vec::new();
    for (a, targets) in &edges {
        for b in targets {
            if a < b && edges.get(b).is_some_and(|t| t.contains(a)) {
                cycles.push(format!("{} <-> {}", a.join("::"), b.join("::")));
            }
        }
    }
    assert!(
        cycles.is_empty(),
        "files that import each other: {cycles:#?}"
    );
}

#[test]
fn top_level_modules_import_only_downward() {
    let layer = |name: &str| {
        LAYERS
            .iter()
            .position(|l| l.contains(&name))
            .unwrap_or_else(|| panic!("module `{name}` is in no layer of LAYERS"))
    };
    let mut upward = BTreeSet::new();
    let mut top: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    // lib.rs (the empty module path) only declares and re-exports.
    for (a, targets) in edges().into_iter().filter(|(a, _)| !a.is_empty()) {
        for b in targets {
            if a[0] != b[0] {
                top.entry(a[0].clone()).or_default().insert(b[0].clone());
                if layer(&b[0]) < layer(&a[0]) {
                    upward.insert(format!("{} -> {}", a.join("::"), b.join("::")));
                }
            }
        }
    }
    assert!(upward.is_empty(), "imports that point up: {upward:#?}");
    for (a, targets) in &top {
        for b in targets {
            assert!(
                !top.get(b).is_some_and(|t| t.contains(a)),
                "top-level modules {a} and {b} import each other"
            );
        }
    }
}

/// The checker's reading of paths: `use` groups expanded, `super::super::` counted, and a
/// `crate::` inside another path not taken for the crate root.
#[test]
fn the_checker_sees_paths_groups_and_supers() {
    let found = paths_after(
        "use crate::{model::{Design, Links}, error::Result};",
        "crate::",
    );
    let paths: Vec<String> = found.iter().map(|(_, p)| p.join("::")).collect();
    assert_eq!(paths, ["model::Design", "model::Links", "error::Result"]);
    let found = paths_after("see [`super::super::phase`]", "super::");
    assert_eq!(found[0].0, 2);
    assert_eq!(found[0].1, ["phase"]);
    assert!(paths_after("irs_uav::crate::x", "crate::").is_empty());
}
