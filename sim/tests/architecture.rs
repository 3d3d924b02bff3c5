//! The library's folders are floors: each top-level module of `sim/src` uses only those declared
//! before it in `lib.rs`, whose `pub mod` lines, bottom floor first, are the one place the order
//! is written. Inside a floor, no module uses one that uses it back. The graph is built from the
//! source text — every `crate::…` and `super::…` path and every `use` of a child module, comments
//! left out — so the check needs no tool beyond the test suite;
//! `cargo modules dependencies --lib -p cdsim --acyclic` (cargo-modules) checks the cycles from
//! rust-analyzer's view.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// `a::b` for `src/a/b.rs` or `src/a/b/mod.rs`; `""` for `src/lib.rs`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts.join("::")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") && p.file_name().unwrap() != "main.rs" {
            out.push(p);
        }
    }
}

fn join(a: &str, b: &str) -> String {
    if a.is_empty() {
        b.to_owned()
    } else {
        format!("{a}::{b}")
    }
}

fn parent(m: &str) -> String {
    m.rsplit_once("::")
        .map_or(String::new(), |(p, _)| p.to_owned())
}

/// The identifiers of a path starting at `text` (`a::b::{c, d}` gives `a`, `b`).
fn segments(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    loop {
        let end = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if end == 0 {
            break;
        }
        out.push(rest[..end].to_owned());
        match rest[end..].strip_prefix("::") {
            Some(r) => rest = r,
            None => break,
        }
    }
    out
}

/// The longest known module reached from `base` along `segs`.
fn resolve(modules: &BTreeSet<String>, base: &str, segs: &[String]) -> String {
    let mut m = base.to_owned();
    for s in segs {
        let next = join(&m, s);
        if modules.contains(&next) {
            m = next;
        } else {
            break;
        }
    }
    m
}

/// Edges `module → module it uses` of the crate under `src`.
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(src, f)).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let me = module_of(src, f);
        let text = std::fs::read_to_string(f).unwrap();
        let code: String = text
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let mut targets = BTreeSet::new();
        for (i, _) in code.match_indices("crate::") {
            let segs = segments(&code[i + "crate::".len()..]);
            targets.insert(resolve(&modules, "", &segs));
        }
        for (i, _) in code.match_indices("super::") {
            let rest = &code[i + "super::".len()..];
            let up = parent(&me);
            // `super::{a, b}`: each name in the braces.
            if let Some(inner) = rest.strip_prefix('{') {
                for name in inner[..inner.find('}').unwrap()].split(',') {
                    targets.insert(resolve(&modules, &up, &segments(name.trim())));
                }
            } else {
                targets.insert(resolve(&modules, &up, &segments(rest)));
            }
        }
        // `use child::…` inside a module's own file.
        for line in code.lines() {
            let line = line.trim_start().trim_start_matches("pub ");
            if let Some(rest) = line.strip_prefix("use ") {
                let segs = segments(rest);
                if let Some(first) = segs.first()
                    && modules.contains(&join(&me, first))
                {
                    targets.insert(resolve(&modules, &me, &segs));
                }
            }
        }
        targets.remove(&me);
        edges.entry(me).or_default().extend(targets);
    }
    edges
}

/// A cycle through the graph, if there is one.
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_owned(), 1);
        stack.push(m.to_owned());
        for n in edges.get(m).into_iter().flatten() {
            match state.get(n.as_str()) {
                Some(1) => {
                    let from = stack.iter().position(|s| s == n).unwrap();
                    let mut cycle = stack[from..].to_vec();
                    cycle.push(n.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(n, edges, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(m.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in edges.keys() {
        if !state.contains_key(m.as_str())
            && let Some(c) = visit(m, edges, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

fn name(m: &str) -> &str {
    if m.is_empty() { "crate" } else { m }
}

/// The floors, bottom first: the top-level modules in the order `lib.rs` declares them.
fn floors(src: &Path) -> Vec<String> {
    std::fs::read_to_string(src.join("lib.rs"))
        .unwrap()
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';').trim().to_owned())
        .collect()
}

/// The uses that run from a floor to one above it, as `(module, module it uses)`.
fn back_arrows(src: &Path) -> Vec<(String, String)> {
    let floors = floors(src);
    let floor = |m: &str| {
        let top = m.split("::").next().unwrap_or(m);
        floors.iter().position(|f| f == top)
    };
    let mut back = Vec::new();
    for (m, to) in graph(src) {
        for t in to {
            if let (Some(a), Some(b)) = (floor(&m), floor(&t))
                && b > a
            {
                back.push((m.clone(), t));
            }
        }
    }
    back
}

#[test]
fn every_folder_uses_only_the_folders_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let floors = floors(&src);
    // The order is real: the contracts below what implements them, the composition on top.
    let at = |m: &str| floors.iter().position(|f| f == m).unwrap();
    assert!(at("interface") < at("physics") && at("physics") < at("run"));
    assert!(at("metrics") < at("record") && at("run") < at("studies"));
    assert!(at("studies") < at("cli"));
    let back = back_arrows(&src);
    assert!(
        back.is_empty(),
        "uses that run back up the floors ({}): {back:?}",
        floors.join(" < ")
    );
}

#[test]
fn the_floor_rule_finds_a_planted_back_arrow() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    for d in ["low", "high"] {
        std::fs::create_dir(src.join(d)).unwrap();
    }
    std::fs::write(src.join("lib.rs"), "pub mod low;\npub mod high;\n").unwrap();
    std::fs::write(src.join("low/mod.rs"), "pub mod a;\n").unwrap();
    std::fs::write(src.join("high/mod.rs"), "pub mod b;\n").unwrap();
    std::fs::write(
        src.join("high/b.rs"),
        "use crate::low::a::A;\npub struct B(A);\n",
    )
    .unwrap();
    std::fs::write(src.join("low/a.rs"), "pub struct A;\n").unwrap();
    assert!(back_arrows(src).is_empty());
    // The lower floor reaches up: no cycle, but an arrow against the order.
    std::fs::write(
        src.join("low/a.rs"),
        "pub struct A;\npub fn f(_: crate::high::b::B) {}\n",
    )
    .unwrap();
    assert_eq!(
        back_arrows(src),
        [("low::a".to_owned(), "high::b".to_owned())]
    );
}

#[test]
fn no_module_of_the_library_uses_one_that_uses_it_back() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let edges = graph(&src);
    // The graph is real: the loop uses the plant trait, the physics plant implements it.
    assert!(
        edges["run::closed_loop"].contains("interface::plant")
            && edges["physics"].contains("interface::plant")
    );
    if let Some(cycle) = find_cycle(&edges) {
        let path: Vec<&str> = cycle.iter().map(|m| name(m)).collect();
        panic!("modules in a circle: {}", path.join(" → "));
    }
}

#[test]
fn the_cycle_check_finds_a_planted_circle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(src.join("lib.rs"), "pub mod a;\npub mod b;\n").unwrap();
    std::fs::write(src.join("a.rs"), "use crate::b::B;\npub struct A;\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub struct B(crate::a::A);\n").unwrap();
    assert!(find_cycle(&graph(src)).is_some());
    std::fs::write(
        src.join("b.rs"),
        "// crate::a::A in a comment only\npub struct B;\n",
    )
    .unwrap();
    assert!(find_cycle(&graph(src)).is_none());
}

#[test]
fn only_the_runner_and_the_probe_name_the_physics() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let edges = graph(&src);
    let users: Vec<&str> = edges
        .iter()
        // The runner builds the physics plant; the probe of Eq. 3 builds worlds to push on.
        .filter(|(m, to)| !m.starts_with("physics") && to.iter().any(|t| t.starts_with("physics")))
        .map(|(m, _)| name(m))
        .collect();
    assert_eq!(
        users,
        ["run::runner", "studies::probe"],
        "modules that know the physics"
    );
}
