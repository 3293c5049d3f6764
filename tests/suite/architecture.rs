//! Data flows one way (docs/ARCHITECTURE.md, "Layer order"): every path from
//! one module directly under src/ to another (a `use`, a `crate::` or
//! `super::` path, a re-export followed to where the item is defined) goes to
//! a module on a lower line of the declared order, so no cycle can close
//! between them; the same for python/src's files. Inside `data` and `synth`
//! the folder's own modules import each other without a cycle. And the size
//! bars: no file over 800 lines, no function over 200.
//!
//! The checks are also run on small made-up trees with a bad import, so a
//! checker that stopped seeing imports would fail here too.

mod scan;

use scan::{Crate, SourceFile};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Folders whose own modules must not import each other in a cycle.
const ACYCLIC_INSIDE: [&str; 2] = ["data", "synth"];

/// The bars on size.
const MAX_FILE_LINES: usize = 800;
const MAX_FN_LINES: usize = 200;

/// Functions over the bar, each still to be split (none today: keep it so).
/// Each entry must still be over the bar, so the list only shrinks.
const LONG_FN_EXCEPTIONS: &[(&str, &str)] = &[];

/// Files over the bar today, each still to be split (the same rule).
const LONG_FILE_EXCEPTIONS: &[&str] = &[];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every .rs file under `dir` as (path relative to `dir`, text).
fn rust_files(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("source folder reads") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, std::fs::read_to_string(&p).expect("source reads")));
            }
        }
    }
    out.sort();
    out
}

/// The layer order of a fenced block ```` ```<tag> ```` in the text: one
/// line per layer, lowest first, module names separated by spaces.
fn layers(doc: &str, tag: &str) -> Vec<Vec<String>> {
    let fence = format!("```{tag}\n");
    let start = doc
        .find(&fence)
        .unwrap_or_else(|| panic!("docs/ARCHITECTURE.md has no ```{tag} block"));
    let body = &doc[start + fence.len()..];
    let body = &body[..body.find("```").expect("the block is closed")];
    body.lines()
        .map(|l| {
            l.split('#')
                .next()
                .unwrap()
                .split_whitespace()
                .map(str::to_string)
                .collect()
        })
        .filter(|l: &Vec<String>| !l.is_empty())
        .collect()
}

/// An import between two units of a graph: where it is written.
#[derive(Debug, Clone)]
struct Edge {
    from: String,
    to: String,
    at: String,
}

/// The imports between the units `unit` assigns to module paths (None: not a unit).
fn edges(krate: &Crate, unit: impl Fn(&[String]) -> Option<String>) -> Vec<Edge> {
    let mut out = Vec::new();
    for r in &krate.references {
        let (Some(a), Some(b)) = (unit(&r.from), unit(&r.target)) else {
            continue;
        };
        if a != b {
            out.push(Edge {
                from: a,
                to: b,
                at: format!("{}:{} (`{}`)", r.file, r.line, r.target.join("::")),
            });
        }
    }
    out
}

/// Imports that do not go to a lower layer, and units missing from (or
/// stale in) the order.
fn order_violations(
    units: &BTreeSet<String>,
    order: &[Vec<String>],
    edges: &[Edge],
) -> Vec<String> {
    let mut rank = BTreeMap::new();
    let mut out = Vec::new();
    for (i, layer) in order.iter().enumerate() {
        for m in layer {
            if rank.insert(m.clone(), i).is_some() {
                out.push(format!("`{m}` is listed twice in the layer order"));
            }
            if !units.contains(m) {
                out.push(format!("`{m}` is in the layer order but is not a module"));
            }
        }
    }
    for u in units {
        if !rank.contains_key(u) {
            out.push(format!(
                "`{u}` is not in the layer order: put it on its layer"
            ));
        }
    }
    for e in edges {
        if let (Some(a), Some(b)) = (rank.get(&e.from), rank.get(&e.to)) {
            if b >= a {
                out.push(format!(
                    "{}: `{}` imports `{}`, which is not on a lower layer",
                    e.at, e.from, e.to
                ));
            }
        }
    }
    out
}

/// The cycles of a graph: each strongly connected set of two or more units,
/// with one import of each edge inside it.
fn cycles(edges: &[Edge]) -> Vec<String> {
    let mut next: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for e in edges {
        next.entry(&e.from).or_default().insert(&e.to);
        next.entry(&e.to).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(u) = stack.pop() {
            for &v in &next[u] {
                if seen.insert(v) {
                    stack.push(v);
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&str, BTreeSet<&str>> = next.keys().map(|&u| (u, reach(u))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for &u in next.keys() {
        if done.contains(u) || !reaches[u].contains(u) {
            continue;
        }
        let set: BTreeSet<&str> = reaches[u]
            .iter()
            .copied()
            .filter(|v| reaches[v].contains(u))
            .collect();
        done.extend(set.iter().copied());
        let mut shown: BTreeMap<(&str, &str), &str> = BTreeMap::new();
        for e in edges {
            if set.contains(e.from.as_str()) && set.contains(e.to.as_str()) {
                shown.entry((&e.from, &e.to)).or_insert(&e.at);
            }
        }
        let lines: Vec<String> = shown
            .iter()
            .map(|((a, b), at)| format!("  {a} -> {b}: {at}"))
            .collect();
        out.push(format!(
            "cycle between {}:\n{}",
            set.into_iter().collect::<Vec<_>>().join(", "),
            lines.join("\n")
        ));
    }
    out
}

/// Everything the architecture rules find wrong with a crate given as
/// (path under its source root, text): `order` for its top-level units,
/// `root_unit` the name of the crate root file's unit (None: the root is
/// not a unit), `skip` top-level names that belong to another crate.
fn problems(
    files: &[(String, String)],
    shown_prefix: &str,
    order: &[Vec<String>],
    root_unit: Option<&str>,
    skip: &[&str],
) -> Vec<String> {
    let sources: Vec<SourceFile> = files
        .iter()
        .filter(|(rel, _)| {
            let first = rel.split('/').next().unwrap().trim_end_matches(".rs");
            !skip.contains(&first)
        })
        .map(|(rel, text)| SourceFile::new(rel, format!("{shown_prefix}{rel}"), text))
        .collect();
    let krate = Crate::new(&sources);
    let top = |m: &[String]| match m.first() {
        Some(first) => Some(first.clone()),
        None => root_unit.map(str::to_string),
    };
    let units: BTreeSet<String> = sources.iter().filter_map(|f| top(&f.module)).collect();
    let top_edges = edges(&krate, top);
    let mut out = order_violations(&units, order, &top_edges);
    out.extend(cycles(&top_edges));
    for folder in ACYCLIC_INSIDE {
        if !units.contains(folder) {
            continue;
        }
        let inner = |m: &[String]| (m.len() >= 2 && m[0] == folder).then(|| m[..2].join("/"));
        out.extend(cycles(&edges(&krate, inner)));
    }
    out
}

fn architecture_doc() -> String {
    std::fs::read_to_string(root().join("docs/ARCHITECTURE.md")).expect("docs/ARCHITECTURE.md")
}

#[test]
fn imports_follow_the_layer_order_in_src() {
    let order = layers(&architecture_doc(), "layers");
    let files = rust_files(&root().join("src"));
    // main.rs and cli/ are the binary's crate, over the whole library.
    let found = problems(&files, "src/", &order, None, &["main", "cli"]);
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn imports_follow_the_layer_order_in_python_src() {
    let order = layers(&architecture_doc(), "layers-python");
    let files = rust_files(&root().join("python/src"));
    let found = problems(&files, "python/src/", &order, Some("lib"), &[]);
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// A made-up crate: `low` below `high`, and a folder `data` with two files.
fn toy(extra: &[(&str, &str)]) -> Vec<String> {
    let mut files: Vec<(String, String)> = vec![
        (
            "lib.rs".into(),
            "pub mod low; pub mod high; pub mod data;".into(),
        ),
        ("low.rs".into(), "pub fn f() {}\n".into()),
        (
            "high.rs".into(),
            "use crate::low::f;\npub fn g() { f() }\n".into(),
        ),
        (
            "data/mod.rs".into(),
            "mod a; mod b; pub use a::A; pub use b::*;\n".into(),
        ),
        ("data/a.rs".into(), "pub struct A;\n".into()),
        ("data/b.rs".into(), "pub struct B(super::A);\n".into()),
    ];
    for (rel, text) in extra {
        match files.iter_mut().find(|(r, _)| r == rel) {
            Some(f) => f.1.push_str(text),
            None => files.push((rel.to_string(), text.to_string())),
        }
    }
    let order = vec![
        vec!["data".to_string()],
        vec!["low".into()],
        vec!["high".into()],
    ];
    problems(&files, "", &order, None, &[])
}

#[test]
fn the_checker_sees_bad_imports() {
    assert_eq!(toy(&[]), Vec::<String>::new(), "the clean toy passes");
    // An import up the order, written three ways.
    for bad in [
        "use crate::high::g;\n",
        "pub fn h() { crate::high::g() }\n",
        "use crate::{data, high::{self, g as other}};\n",
    ] {
        let found = toy(&[("low.rs", bad)]);
        assert!(
            found.iter().any(|p| p.contains("`low` imports `high`")),
            "{bad}: {found:?}"
        );
        assert!(
            found
                .iter()
                .any(|p| p.starts_with("cycle between high, low")),
            "{found:?}"
        );
    }
    // A comment or a string naming the path is no import.
    let quiet = toy(&[(
        "low.rs",
        "// crate::high::g\nconst S: &str = \"crate::high\";\n",
    )]);
    assert!(quiet.is_empty(), "{quiet:?}");
    // A cycle inside `data`, one side through a glob re-export of the parent.
    let found = toy(&[("data/a.rs", "fn k(_: super::B) {}\n")]);
    assert!(
        found
            .iter()
            .any(|p| p.starts_with("cycle between data/a, data/b")),
        "{found:?}"
    );
    // A module missing from the order.
    let found = toy(&[("lib.rs", "pub mod extra;"), ("extra.rs", "")]);
    assert!(
        found
            .iter()
            .any(|p| p.contains("`extra` is not in the layer order")),
        "{found:?}"
    );
}

/// Every .rs file of src/ and python/src, shown by its path in the repository.
fn all_sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for dir in ["src", "python/src"] {
        for (rel, text) in rust_files(&root().join(dir)) {
            out.push((format!("{dir}/{rel}"), text));
        }
    }
    out
}

#[test]
fn no_file_over_800_lines() {
    let sources = all_sources();
    let lines = |p: &str| {
        sources
            .iter()
            .find(|(q, _)| q == p)
            .map(|(_, t)| t.lines().count())
    };
    for p in LONG_FILE_EXCEPTIONS {
        assert!(
            lines(p).is_some_and(|n| n > MAX_FILE_LINES),
            "{p} is no longer over {MAX_FILE_LINES} lines: remove it from LONG_FILE_EXCEPTIONS"
        );
    }
    let long: Vec<String> = sources
        .iter()
        .map(|(p, text)| (p, text.lines().count()))
        .filter(|(p, n)| *n > MAX_FILE_LINES && !LONG_FILE_EXCEPTIONS.contains(&p.as_str()))
        .map(|(p, n)| format!("{p}: {n} lines"))
        .collect();
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn no_function_over_200_lines() {
    let mut long = Vec::new();
    let mut excepted_seen = BTreeSet::new();
    for (path, text) in all_sources() {
        for f in scan::functions(&scan::tokens(&text)) {
            if f.lines <= MAX_FN_LINES {
                continue;
            }
            if LONG_FN_EXCEPTIONS.contains(&(path.as_str(), f.name.as_str())) {
                excepted_seen.insert((path.clone(), f.name.clone()));
            } else {
                long.push(format!(
                    "{path}:{} fn {}: {} lines",
                    f.line, f.name, f.lines
                ));
            }
        }
    }
    for &(path, name) in LONG_FN_EXCEPTIONS {
        assert!(
            excepted_seen.contains(&(path.to_string(), name.to_string())),
            "{path} fn {name} is no longer over {MAX_FN_LINES} lines: remove it from LONG_FN_EXCEPTIONS"
        );
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn function_spans_are_measured() {
    let text = "fn a() -> Vec<u8> {\n    let x = '{';\n    \"}\";\n    vec![]\n}\ntrait T { fn b(&self); }\n";
    let spans = scan::functions(&scan::tokens(text));
    let got: Vec<(&str, usize)> = spans.iter().map(|f| (f.name.as_str(), f.lines)).collect();
    assert_eq!(got, vec![("a", 5)]);
}
