//! What Cargo cannot check of the layering: that no import cycle exists inside a crate, of
//! any length, between files or between the modules that hold them. (Between crates the
//! build holds the rule: `irs-uav-model` ← `irs-uav-kernels` ← `irs-uav-solver` ← `irs-uav`,
//! and a crate that names one above it does not compile.)
//!
//! Every `crate::…` and `super::…` path in a crate's `src/` (intra-doc links included, since
//! they name a module too) and every use of a child module by its parent is an edge from one
//! file to another. The graph of files, and the graph of modules at every depth (each file
//! taken as its enclosing module), must have no cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The source folders of the workspace's crates, bottom layer first.
const CRATES: [&str; 4] = [
    "crates/model/src",
    "crates/kernels/src",
    "crates/solver/src",
    "src",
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
/// with the groups of a `use …::{a::b, c}` expanded into one path each, and the number of
/// `super::` that lead them. A `super::` inside an inline module (`mod avx { … }`) first
/// leaves that module: those are not counted.
fn paths_after(text: &str, prefix: &str) -> Vec<(usize, Vec<String>)> {
    let inline = inline_modules(text);
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find(prefix) {
        let before = rest[..at].chars().next_back();
        let start = at + prefix.len();
        let position = text.len() - rest.len() + at;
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
        if prefix == "super::" {
            let depth = inline.iter().filter(|r| r.contains(&position)).count();
            if supers <= depth {
                rest = &rest[start..];
                continue;
            }
            supers -= depth;
        }
        for path in expand(tail) {
            out.push((supers, path));
        }
        rest = &rest[start..];
    }
    out
}

/// The byte ranges of the inline modules (`mod name { … }`, `pub mod name { … }`) in `text`.
fn inline_modules(text: &str) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    for (at, _) in text.match_indices("mod ") {
        let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
        let lead = text[line_start..at].trim();
        if !(lead.is_empty() || lead.starts_with("pub")) {
            continue;
        }
        let after = &text[at + "mod ".len()..];
        let name_len = after
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        if let Some(body) = after[name_len..].trim_start().strip_prefix('{') {
            let open = text.len() - body.len();
            out.push(open..open + matching_brace(body));
        }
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

/// What a module re-exports from modules of its own crate: its `pub use a::b::Item` lines
/// map `Item` to `a::b` (and a glob `pub use a::*` maps `"*"` to `a`), so that a path
/// through the re-export names the module that holds the item, not the one that passes
/// it on.
type Reexports = BTreeMap<Module, BTreeMap<String, Module>>;

fn reexports(texts: &BTreeMap<Module, String>, modules: &BTreeSet<Module>) -> Reexports {
    let mut out = Reexports::new();
    for (me, text) in texts {
        for (at, _) in text.match_indices("pub use ") {
            let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
            if !text[line_start..at].trim().is_empty() {
                continue;
            }
            let tail = &text[at + "pub use ".len()..];
            let statement = &tail[..tail.find(';').unwrap_or(tail.len())];
            for path in expand(statement.trim()) {
                let glob = statement.trim_end().ends_with('*');
                let Some((item, module)) = path.split_last() else {
                    continue;
                };
                let (item, module) = if glob {
                    (&"*".to_string(), &path[..])
                } else {
                    (item, module)
                };
                let mut full = match module.first().map(String::as_str) {
                    Some("crate") => module[1..].to_vec(),
                    Some("super") => me[..me.len().saturating_sub(1)].to_vec(),
                    _ => me.clone(),
                };
                let relative = usize::from(matches!(
                    module.first().map(String::as_str),
                    Some("crate" | "super" | "self")
                ));
                full.extend(module[relative..].iter().cloned());
                let name = item.clone();
                if modules.contains(&full) && &full != me {
                    out.entry(me.clone()).or_default().insert(name, full);
                }
            }
        }
    }
    out
}

/// The module of the crate that `path` names: its longest prefix that is a module, or, where
/// the next segment is an item that module re-exports, the module the item comes from.
fn resolve(modules: &BTreeSet<Module>, reexports: &Reexports, path: &[String]) -> Option<Module> {
    let n = (1..=path.len())
        .rev()
        .find(|&n| modules.contains(&path[..n]))?;
    let module = path[..n].to_vec();
    let passed_on = path.get(n).and_then(|item| {
        let table = reexports.get(&module)?;
        table.get(item).or_else(|| table.get("*"))
    });
    Some(passed_on.cloned().unwrap_or(module))
}

/// Every edge from one module (file) of the crate under `src` to another that the source
/// names.
fn edges(src: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let mut files = Vec::new();
    sources(src, &mut files);
    // The binary (main.rs and its cli.rs) is the front end, above every layer.
    files.retain(|f| f != &src.join("main.rs") && f != &src.join("cli.rs"));
    // A file's unit tests (from its `#[cfg(test)]` on, by convention its last item) are an
    // inline child module whose `super::` is the file itself: not an import of the file.
    let texts: BTreeMap<Module, String> = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("").to_string();
            (module_of(src, f), code)
        })
        .collect();
    let modules: BTreeSet<Module> = texts.keys().cloned().collect();
    let reexports = reexports(&texts, &modules);
    let mut edges: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    for (me, text) in &texts {
        let mut add = |target: Option<Module>| {
            if let Some(t) = target.filter(|t| t != me) {
                edges.entry(me.clone()).or_default().insert(t);
            }
        };
        for (_, path) in paths_after(text, "crate::") {
            add(resolve(&modules, &reexports, &path));
        }
        for (supers, path) in paths_after(text, "super::") {
            // In `a/b.rs` (module a::b), `super::` is `a`; in `a/b/mod.rs` it is `a` too.
            let Some(base) = me.len().checked_sub(supers) else {
                continue;
            };
            let mut full = me[..base].to_vec();
            full.extend(path);
            add(resolve(&modules, &reexports, &full));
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

/// The cycles of `graph`: its strongly connected components of more than one node
/// (Tarjan's algorithm), each sorted.
fn cycles(graph: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<Module>> {
    struct Search<'a> {
        graph: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<&'a Module, usize>,
        low: BTreeMap<&'a Module, usize>,
        stack: Vec<&'a Module>,
        on_stack: BTreeSet<&'a Module>,
        found: Vec<Vec<Module>>,
    }
    impl<'a> Search<'a> {
        fn visit(&mut self, node: &'a Module) {
            let at = self.index.len();
            self.index.insert(node, at);
            self.low.insert(node, at);
            self.stack.push(node);
            self.on_stack.insert(node);
            for next in self.graph.get(node).into_iter().flatten() {
                if !self.index.contains_key(next) {
                    self.visit(next);
                    let low = self.low[node].min(self.low[next]);
                    self.low.insert(node, low);
                } else if self.on_stack.contains(next) {
                    let low = self.low[node].min(self.index[next]);
                    self.low.insert(node, low);
                }
            }
            if self.low[node] == self.index[node] {
                let mut component = Vec::new();
                while let Some(top) = self.stack.pop() {
                    self.on_stack.remove(top);
                    component.push(top.clone());
                    if top == node {
                        break;
                    }
                }
                if component.len() > 1 {
                    component.sort();
                    self.found.push(component);
                }
            }
        }
    }
    let mut search = Search {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        found: Vec::new(),
    };
    for node in graph.keys() {
        if !search.index.contains_key(node) {
            search.visit(node);
        }
    }
    search.found
}

/// `graph` with each node cut to its first `depth` segments (its enclosing module at that
/// depth), self-edges dropped.
fn at_depth(
    graph: &BTreeMap<Module, BTreeSet<Module>>,
    depth: usize,
) -> BTreeMap<Module, BTreeSet<Module>> {
    let cut = |m: &Module| m[..m.len().min(depth)].to_vec();
    let mut out: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    for (a, targets) in graph {
        for b in targets {
            let (a, b) = (cut(a), cut(b));
            if a != b {
                out.entry(a).or_default().insert(b);
            }
        }
    }
    out
}

#[test]
fn no_import_cycle_between_files_or_modules() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    for krate in CRATES {
        let graph = edges(&root.join(krate));
        let deepest = graph.keys().map(Vec::len).max().unwrap_or(0);
        for depth in 1..=deepest {
            let folded = at_depth(&graph, depth);
            for cycle in cycles(&folded) {
                let inside: Vec<String> = cycle
                    .iter()
                    .flat_map(|a| {
                        let targets = folded.get(a).into_iter().flatten();
                        targets
                            .filter(|b| cycle.contains(b))
                            .map(move |b| format!("{} -> {}", a.join("::"), b.join("::")))
                    })
                    .collect();
                found.push(format!("{krate}, depth {depth}: {}", inside.join(", ")));
            }
        }
    }
    assert!(found.is_empty(), "import cycles: {found:#?}");
}

/// The cycle search on a graph written out: a five-file ring is found whole, a chain beside
/// it is not, and cutting to depth 1 folds the ring's files into the modules that hold them.
#[test]
fn the_cycle_search_finds_a_long_ring() {
    let m = |s: &str| s.split("::").map(String::from).collect::<Module>();
    let mut graph: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    let ring = [
        "study::output",
        "study::plots",
        "study::results",
        "study::row",
        "study::runner",
    ];
    for (i, a) in ring.iter().enumerate() {
        graph
            .entry(m(a))
            .or_default()
            .insert(m(ring[(i + 1) % ring.len()]));
    }
    graph
        .entry(m("output::files"))
        .or_default()
        .insert(m("plot::render"));
    graph
        .entry(m("study::row"))
        .or_default()
        .insert(m("output::files"));
    let found = cycles(&graph);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].len(), 5);
    assert!(cycles(&at_depth(&graph, 1)).is_empty());
    graph
        .entry(m("plot::render"))
        .or_default()
        .insert(m("study::row"));
    assert_eq!(
        cycles(&at_depth(&graph, 1)).len(),
        1,
        "study -> output -> plot -> study"
    );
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
    let found = paths_after(
        "mod avx {\n    use super::step;\n    use super::super::kernels;\n}",
        "super::",
    );
    assert_eq!(
        found.len(),
        1,
        "the first super:: of an inline module is the file itself"
    );
    assert_eq!(found[0], (1, vec!["kernels".to_string()]));
}
