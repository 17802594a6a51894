//! No import circles between the source files of the workspace's crates.
//!
//! Each `.rs` file is a node; a `crate::…`, `super::…` or `self::…` path in
//! it is an edge to the file that defines what the path names (a path that
//! stops at a directory's `mod.rs` goes on to the child file that defines the
//! named item). Test modules (`#[cfg(test)]`) and comments are left out: a
//! test may use anything, a doc link is not a dependency. A directory's
//! `mod.rs` and its own child files are one unit: the `mod.rs` declares,
//! re-exports and composes its children (`physics/world/mod.rs` holds the
//! `StartStates` of `world/starts.rs`), so its paths into them are not
//! counted; a child's paths to its parent are. A circle means two
//! files cannot be read, tested or moved apart, which is what the simulator's
//! layout by concept is for.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One crate's source tree: module path (`physics::world`) -> file text.
struct CrateSource {
    files: BTreeMap<String, String>,
}

fn module_path(root: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(root).expect("under the crate root");
    let mut parts: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
        parts.push(stem.to_string());
    }
    parts.join("::")
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source directory") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            // Binaries are their own crates, each a thin layer over the library.
            if path.file_name().is_some_and(|n| n == "bin") {
                continue;
            }
            walk(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The text without comments and without its `#[cfg(test)]` modules.
fn code_only(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(at) => &text[..at],
        None => text,
    };
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut in_string = false;
        let bytes = line.as_bytes();
        let mut end = line.len();
        let mut i = 0;
        while i < bytes.len() {
            match bytes[i] {
                b'\\' if in_string => i += 1,
                b'"' => in_string = !in_string,
                b'/' if !in_string && bytes.get(i + 1) == Some(&b'/') => {
                    end = i;
                    break;
                }
                _ => {}
            }
            i += 1;
        }
        out.push_str(&line[..end]);
        out.push('\n');
    }
    out
}

fn load(root: &Path) -> CrateSource {
    let mut paths = Vec::new();
    walk(root, &mut paths);
    let files = paths
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).expect("readable source file");
            (module_path(root, p), code_only(&text))
        })
        .collect();
    CrateSource { files }
}

fn is_ident_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Expands the use tree that starts at `at` (just after `crate::` etc.) into
/// full segment lists, appending to `out` with `prefix` in front.
fn expand(text: &[u8], mut at: usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
    let mut path = prefix;
    loop {
        at = skip_space(text, at);
        if text.get(at) == Some(&b'{') {
            at += 1;
            loop {
                at = expand(text, at, path.clone(), out);
                at = skip_rename(text, at);
                match text.get(at) {
                    Some(b',') => at = skip_space(text, at + 1),
                    Some(b'}') => return at + 1,
                    _ => return at,
                }
                if text.get(at) == Some(&b'}') {
                    return at + 1;
                }
            }
        }
        let start = at;
        while at < text.len() && is_ident_byte(text[at]) {
            at += 1;
        }
        if at == start {
            out.push(path);
            return at;
        }
        path.push(String::from_utf8_lossy(&text[start..at]).into_owned());
        if text[at..].starts_with(b"::") {
            at += 2;
        } else {
            out.push(path);
            return at;
        }
    }
}

fn skip_space(text: &[u8], mut at: usize) -> usize {
    while at < text.len() && text[at].is_ascii_whitespace() {
        at += 1;
    }
    at
}

/// Past whitespace and an `as name` rename after a use-tree item.
fn skip_rename(text: &[u8], at: usize) -> usize {
    let mut at = skip_space(text, at);
    if text[at..].starts_with(b"as") && text.get(at + 2).is_some_and(|b| b.is_ascii_whitespace()) {
        at = skip_space(text, at + 2);
        while at < text.len() && is_ident_byte(text[at]) {
            at += 1;
        }
        at = skip_space(text, at);
    }
    at
}

/// Every path in `text` that starts with `crate::`, `super::` or `self::`,
/// resolved to absolute segments from the crate root.
fn paths_in(module: &str, text: &str) -> Vec<Vec<String>> {
    let bytes = text.as_bytes();
    let here: Vec<String> =
        if module.is_empty() { Vec::new() } else { module.split("::").map(str::to_string).collect() };
    let mut out = Vec::new();
    for (key, base) in [
        ("crate::", Vec::new()),
        ("super::", {
            // In `a/b.rs`, `super` is `a`; in `a/b/mod.rs` (module a::b) it is `a` too.
            let mut p = here.clone();
            p.pop();
            p
        }),
        ("self::", here.clone()),
    ] {
        let mut from = 0;
        while let Some(found) = text[from..].find(key) {
            let at = from + found;
            from = at + key.len();
            if at > 0 && (is_ident_byte(bytes[at - 1]) || bytes[at - 1] == b':') {
                continue;
            }
            expand(bytes, from, base.clone(), &mut out);
        }
    }
    // `super::super::x` and `self::x` in the middle of a path.
    for path in &mut out {
        let mut normal: Vec<String> = Vec::new();
        for seg in path.drain(..) {
            match seg.as_str() {
                "super" => {
                    normal.pop();
                }
                "self" => {}
                _ => normal.push(seg),
            }
        }
        *path = normal;
    }
    out
}

/// Names a file defines at its top level (`pub fn x`, `struct X`, …).
fn defined_names(text: &str) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    for line in text.lines() {
        let mut words = line.split_whitespace().peekable();
        while let Some(w) = words.peek() {
            if *w == "pub" || w.starts_with("pub(") || *w == "unsafe" || *w == "async" {
                words.next();
            } else {
                break;
            }
        }
        let Some(kind) = words.next() else { continue };
        if !matches!(kind, "fn" | "struct" | "enum" | "trait" | "const" | "static" | "type" | "union" | "macro_rules!")
        {
            continue;
        }
        if let Some(name) = words.next() {
            let name: String = name.bytes().take_while(|b| is_ident_byte(*b)).map(char::from).collect();
            if !name.is_empty() {
                names.insert(name);
            }
        }
    }
    names
}

/// The file a path names: its longest module prefix, and below a directory
/// module the one child file that defines the next segment.
fn resolve(src: &CrateSource, defs: &BTreeMap<String, BTreeSet<String>>, path: &[String]) -> Option<String> {
    let mut best = None;
    for len in (0..=path.len()).rev() {
        let module = path[..len].join("::");
        if src.files.contains_key(&module) {
            best = Some((module, len));
            break;
        }
    }
    let (module, len) = best?;
    let Some(item) = path.get(len) else { return Some(module) };
    if defs.get(&module).is_some_and(|d| d.contains(item)) {
        return Some(module);
    }
    let prefix = if module.is_empty() { String::new() } else { format!("{module}::") };
    let owners: Vec<&String> = defs
        .iter()
        .filter(|(m, d)| m.starts_with(&prefix) && **m != module && d.contains(item))
        .map(|(m, _)| m)
        .collect();
    match owners.as_slice() {
        [one] => Some((*one).clone()),
        _ => Some(module),
    }
}

fn edges(src: &CrateSource) -> BTreeMap<String, BTreeSet<String>> {
    let defs: BTreeMap<String, BTreeSet<String>> =
        src.files.iter().map(|(m, t)| (m.clone(), defined_names(t))).collect();
    let mut graph = BTreeMap::new();
    for (module, text) in &src.files {
        let is_dir = src.files.keys().any(|m| m.starts_with(&format!("{module}::")) || module.is_empty());
        let mut to = BTreeSet::new();
        for path in paths_in(module, text) {
            if let Some(target) = resolve(src, &defs, &path) {
                // A directory module declares, re-exports and composes its
                // children: one unit with them, not a dependency.
                let child_of_here = module.is_empty() || target.starts_with(&format!("{module}::"));
                if target != *module && !(is_dir && child_of_here) {
                    to.insert(target);
                }
            }
        }
        graph.insert(module.clone(), to);
    }
    graph
}

/// Strongly connected components with more than one file (Tarjan).
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.graph.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !s.graph.contains_key(w) {
                continue;
            }
            if !s.index.contains_key(w) {
                visit(s, w);
                let low = s.low[v].min(s.low[w]);
                s.low.insert(v, low);
            } else if s.on_stack.contains(w) {
                let low = s.low[v].min(s.index[w]);
                s.low.insert(v, low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                s.out.push(component);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

fn report(name: &str, graph: &BTreeMap<String, BTreeSet<String>>, found: &[Vec<String>]) -> String {
    let mut text = String::new();
    for component in found {
        text.push_str(&format!("{name}: circle through {}\n", component.join(", ")));
        for from in component {
            for to in &graph[from] {
                if component.contains(to) {
                    text.push_str(&format!("    {from} -> {to}\n"));
                }
            }
        }
    }
    text
}

fn crate_roots() -> Vec<(&'static str, PathBuf)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    vec![("scoop_toss", root.join("src")), ("scoop_sim", root.join("sim/src")), ("scoop_ppo", root.join("sim/ppo/src"))]
}

#[test]
fn no_source_file_is_part_of_an_import_circle() {
    let mut text = String::new();
    for (name, dir) in crate_roots() {
        let src = load(&dir);
        assert!(src.files.len() > 3, "{name}: found only {} files in {}", src.files.len(), dir.display());
        let graph = edges(&src);
        text.push_str(&report(name, &graph, &circles(&graph)));
    }
    assert!(text.is_empty(), "import circles:\n{text}");
}

/// The graph with every file folded into its top-level module (`physics`,
/// `tasks`, `controller`, …): a circle here is an upward import between
/// the crate's layers even where no two files import each other. Paths to
/// the crate root are left out: the root only re-exports and declares.
fn layers(graph: &BTreeMap<String, BTreeSet<String>>) -> BTreeMap<String, BTreeSet<String>> {
    let top = |m: &str| m.split("::").next().unwrap_or("").to_string();
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (from, tos) in graph {
        let entry = out.entry(top(from)).or_default();
        for to in tos {
            if top(to) != top(from) && !to.is_empty() {
                entry.insert(top(to));
            }
        }
    }
    out.remove("");
    out
}

#[test]
fn no_layer_imports_one_above_it() {
    let mut text = String::new();
    for (name, dir) in crate_roots() {
        let graph = layers(&edges(&load(&dir)));
        text.push_str(&report(name, &graph, &circles(&graph)));
    }
    assert!(text.is_empty(), "circles between top-level modules:\n{text}");
}

#[test]
fn the_checker_finds_a_circle_and_resolves_reexports() {
    let files = [
        ("", "pub mod a;\npub mod b;\n"),
        ("a", "mod inner;\npub use inner::Thing;\nuse crate::b::other;\n"),
        ("a::inner", "pub struct Thing;\n"),
        ("b", "pub fn other() {}\nuse crate::{b::other as _, a::Thing};\n"),
    ];
    let src = CrateSource { files: files.iter().map(|(m, t)| (m.to_string(), code_only(t))).collect() };
    let graph = edges(&src);
    // `crate::a::Thing` is defined in a::inner, so b depends on a::inner, not
    // a (and a rename before it in the group does not hide it).
    assert!(graph["b"].contains("a::inner"), "{graph:?}");
    assert!(graph["a"].contains("b"), "{graph:?}");
    assert!(circles(&graph).is_empty(), "{graph:?}");

    let mut src = src;
    src.files.insert("a::inner".into(), code_only("pub struct Thing;\nuse super::super::b::other;\n"));
    let graph = edges(&src);
    assert_eq!(circles(&graph), vec![vec!["a::inner".to_string(), "b".to_string()]]);
    // Folded into layers, a::inner -> b and b -> a is a circle of a and b.
    assert_eq!(circles(&layers(&graph)), vec![vec!["a".to_string(), "b".to_string()]]);
    // A comment is not a dependency.
    src.files.insert("a::inner".into(), code_only("pub struct Thing; // see crate::b::other\n"));
    assert!(circles(&edges(&src)).is_empty());
}
