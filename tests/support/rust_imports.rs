//! The module tree of a crate's `src/` and the imports between its modules, read from the
//! text alone (no compiler): what `tests/module_graph.rs` checks the house rules on
//! (included there as `#[path = "support/rust_imports.rs"] mod rust_imports;`).
//!
//! A file `src/a/b.rs` (or `src/a/b/mod.rs`) is module `a::b`; `lib.rs` and `main.rs` are
//! the root, and the library's name (`inbetween::`) names the root too, so the binary's
//! `cli/` modules and the library's share one tree. Comments, strings and character
//! literals are skipped. A reference is a path that starts with `crate::`, `super::`,
//! `self::` or the library's name, anywhere in the code, brace groups included
//! (`use crate::a::{b, c::{d, e}}`), and a `use` of a child module by its bare name (the
//! way a `mod.rs` re-exports its files). Inline modules (`mod tests { ... }`) move what
//! `super::` means, and their references count as their file's. A path is resolved to
//! the deepest module it names; a name a module imports or re-exports (`pub use
//! load::parse`) is followed to where it comes from, so `crate::scene::Cycle` counts as an
//! import of the module that defines `Cycle`. References in `#[cfg(test)]` modules (inline,
//! or a file declared so) are marked as the tests' own.

use std::collections::{BTreeMap, BTreeSet};

/// The library's own name, which the binary's modules use for the library's root.
const LIBRARY: &str = "inbetween";

/// How many re-exports a path is followed through before it is taken as found (a guard
/// against a re-export cycle, which the compiler would refuse anyway).
const MAX_ALIAS_HOPS: usize = 16;

/// One token of Rust code, with the line it starts on.
#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    PathSep,
    Punct(char),
}

/// Splits code into identifiers, `::` and single punctuation, skipping white space,
/// comments (nested block comments too), string, byte-string and raw-string literals,
/// character literals and numbers. Lifetimes (`'a`) are dropped like literals.
fn tokens(src: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = src.chars().collect();
    let ident_start = |ch: char| ch.is_alphabetic() || ch == '_';
    let ident_char = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    // Skips to just past `end` (a closing quote or `"#..#`), counting lines on the way.
    let skip_to = |i: &mut usize, line: &mut usize, end: &[char], escapes: bool| {
        while *i < c.len() {
            if escapes && c[*i] == '\\' {
                *line += usize::from(c.get(*i + 1) == Some(&'\n'));
                *i += 2;
                continue;
            }
            if c[*i..].starts_with(end) {
                *i += end.len();
                return;
            }
            if c[*i] == '\n' {
                *line += 1;
            }
            *i += 1;
        }
    };
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i..].starts_with(&['/', '*']) {
                    depth += 1;
                    i += 2;
                } else if c[i..].starts_with(&['*', '/']) {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    line += usize::from(c[i] == '\n');
                    i += 1;
                }
            }
        } else if ch == '"' {
            i += 1;
            skip_to(&mut i, &mut line, &['"'], true);
        } else if ch == '\'' {
            if next == Some('\\') {
                i += 3; // the quote, the backslash and the escaped character
                skip_to(&mut i, &mut line, &['\''], true);
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1; // a lifetime: its name follows as an identifier, harmlessly
            }
        } else if ident_start(ch) {
            // A raw string (r"..", r#".."#, br#".."#) starts like an identifier.
            let r = if ch == 'b' && next == Some('r') {
                i + 1
            } else {
                i
            };
            if c[r] == 'r' && matches!(c.get(r + 1), Some('"') | Some('#')) {
                let hashes = c[r + 1..].iter().take_while(|&&h| h == '#').count();
                if c.get(r + 1 + hashes) == Some(&'"') {
                    let end: Vec<char> = std::iter::once('"')
                        .chain(std::iter::repeat_n('#', hashes))
                        .collect();
                    i = r + 2 + hashes;
                    skip_to(&mut i, &mut line, &end, false);
                    continue;
                }
                if hashes == 1 && c.get(r + 2).is_some_and(|&h| ident_start(h)) {
                    i = r + 2; // a raw identifier, r#name: the name follows
                    continue;
                }
            }
            let start = i;
            while i < c.len() && ident_char(c[i]) {
                i += 1;
            }
            out.push((Tok::Ident(c[start..i].iter().collect()), line));
        } else if ch.is_ascii_digit() {
            while i < c.len() && (ident_char(c[i]) || c[i] == '.') {
                i += 1;
            }
        } else if ch == ':' && next == Some(':') {
            out.push((Tok::PathSep, line));
            i += 2;
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    out
}

/// One path of a use tree, written out whole: `use a::{b, c as d}` has leaves `a::b` and
/// `a::c` (named `d`).
#[derive(Debug)]
struct Leaf {
    segments: Vec<String>,
    /// The name it is imported as: `as NAME`, else its last segment; `None` for a glob.
    name: Option<String>,
}

/// Reads a use tree (or a plain path) at `toks[i]` under `prefix`; returns its leaves and
/// the index just past it. A path stops at anything that is not a name, `::`, a brace
/// group, `*` or `as`.
fn use_tree(toks: &[(Tok, usize)], mut i: usize, prefix: &[String]) -> (Vec<Leaf>, usize) {
    let mut segments = prefix.to_vec();
    let mut leaves = Vec::new();
    if toks.get(i).map(|t| &t.0) == Some(&Tok::PathSep) {
        i += 1; // a leading `::` (an extern crate path)
    }
    loop {
        match toks.get(i).map(|t| &t.0) {
            Some(Tok::Ident(name)) => {
                if name != "self" || segments.is_empty() {
                    segments.push(name.clone());
                }
                i += 1;
            }
            Some(Tok::Punct('{')) => {
                i += 1;
                while let Some(tok) = toks.get(i).map(|t| &t.0) {
                    match tok {
                        Tok::Punct('}') => {
                            i += 1;
                            break;
                        }
                        Tok::Punct(',') => i += 1,
                        _ => {
                            let (inner, next) = use_tree(toks, i, &segments);
                            leaves.extend(inner);
                            if next == i {
                                i += 1; // not a path: skip it rather than stall
                            } else {
                                i = next;
                            }
                        }
                    }
                }
                return (leaves, i);
            }
            Some(Tok::Punct('*')) => {
                leaves.push(Leaf {
                    segments,
                    name: None,
                });
                return (leaves, i + 1);
            }
            _ => {
                // A path that ends in `::` and something else (`f::<T>`): what was read.
                if segments.len() > prefix.len() {
                    let name = segments.last().cloned();
                    leaves.push(Leaf { segments, name });
                }
                return (leaves, i);
            }
        }
        match toks.get(i).map(|t| &t.0) {
            Some(Tok::PathSep) => i += 1,
            Some(Tok::Ident(w)) if w == "as" => {
                let name = match toks.get(i + 1).map(|t| &t.0) {
                    Some(Tok::Ident(a)) => Some(a.clone()),
                    _ => None,
                };
                leaves.push(Leaf { segments, name });
                return (leaves, i + 2);
            }
            _ => {
                let name = segments.last().cloned();
                leaves.push(Leaf { segments, name });
                return (leaves, i);
            }
        }
    }
}

/// One reference found in a file, before resolution.
struct Reference {
    /// The module the path is relative to (the file's, or an inline module inside it).
    inside: Vec<String>,
    segments: Vec<String>,
    /// The name a `use` brings in (`None` for a glob and for a path in code).
    name: Option<String>,
    /// Whether it came from a `use` (only those may start with a bare child module name).
    from_use: bool,
    /// Whether it stands in a `#[cfg(test)]` module.
    test: bool,
    line: usize,
}

/// One import between two modules: the first place it is written.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Import {
    /// The importing module (`scene::load`).
    pub from: String,
    /// The module whose item is used (`trajectory::sources`).
    pub to: String,
    /// `file:line` of the first reference (one in code that ships, when there is one).
    pub at: String,
    /// Whether every reference stands in test code (a `#[cfg(test)]` module, inline or a
    /// file of its own): an import of the tests, not of the module.
    pub test: bool,
}

/// The modules of one crate (library and binary together) and the imports between them.
pub struct Graph {
    /// Every module by its path (`""` is the root).
    pub modules: BTreeSet<String>,
    /// Every file (relative to `src/`) and how many lines it has.
    pub lines: BTreeMap<String, usize>,
    /// Every import between two different modules, one per pair.
    pub imports: Vec<Import>,
}

/// `a::b` for `["a", "b"]`.
fn join(segments: &[String]) -> String {
    segments.join("::")
}

/// The module path of a file under `src/`: `scene/load.rs` is `scene::load`, `scene/mod.rs`
/// is `scene`, `lib.rs` and `main.rs` are the root.
fn module_of(file: &str) -> Vec<String> {
    let stem = file.strip_suffix(".rs").unwrap_or(file);
    let mut parts: Vec<String> = stem.split('/').map(str::to_string).collect();
    if parts.last().is_some_and(|p| p == "mod") || matches!(stem, "lib" | "main") {
        parts.pop();
    }
    parts
}

impl Graph {
    /// Reads the graph from `(path under src/, text)` pairs.
    pub fn from_sources(files: &[(String, String)]) -> Graph {
        let modules: BTreeSet<String> = files.iter().map(|(f, _)| join(&module_of(f))).collect();
        let lines = files
            .iter()
            .map(|(f, text)| (f.clone(), text.lines().count()))
            .collect();
        // Every file's references, and every module's imported names (for re-exports).
        let mut references: Vec<(String, Reference)> = Vec::new();
        let mut aliases: BTreeMap<String, BTreeMap<String, Vec<String>>> = BTreeMap::new();
        let mut test_modules: BTreeSet<Vec<String>> = BTreeSet::new();
        for (file, text) in files {
            let module = module_of(file);
            let (found, tests) = references_in(&module, text);
            test_modules.extend(tests);
            for r in found {
                let is_top = r.inside == module;
                // Only the file's own top-level `use`s are names others can reach.
                if let (true, Some(name), Some(abs)) = (is_top, &r.name, absolute(&modules, &r)) {
                    aliases
                        .entry(join(&module))
                        .or_default()
                        .insert(name.clone(), abs);
                }
                references.push((file.clone(), r));
            }
        }
        let mut graph = Graph {
            modules,
            lines,
            imports: Vec::new(),
        };
        let mut imports: BTreeMap<(String, String), Import> = BTreeMap::new();
        for (file, r) in &references {
            let module = module_of(file);
            let from = join(&module);
            let Some(abs) = absolute(&graph.modules, r) else {
                continue;
            };
            let to = graph.resolve(&aliases, &abs);
            if to.is_empty() || from.is_empty() || to == from {
                continue;
            }
            let test = r.test || (1..=module.len()).any(|k| test_modules.contains(&module[..k]));
            let import = Import {
                from: from.clone(),
                to: to.clone(),
                at: format!("{file}:{}", r.line),
                test,
            };
            let kept = imports.entry((from, to)).or_insert_with(|| import.clone());
            if kept.test && !import.test {
                *kept = import;
            }
        }
        graph.imports = imports.into_values().collect();
        graph
    }

    /// The deepest module `path` names, following imported names to their source.
    fn resolve(
        &self,
        aliases: &BTreeMap<String, BTreeMap<String, Vec<String>>>,
        path: &[String],
    ) -> String {
        let mut path = path.to_vec();
        for _ in 0..MAX_ALIAS_HOPS {
            let k = (0..=path.len())
                .rev()
                .find(|&k| self.modules.contains(&join(&path[..k])))
                .unwrap_or(0);
            let module = join(&path[..k]);
            let Some(target) = path.get(k).and_then(|name| aliases.get(&module)?.get(name)) else {
                return module;
            };
            let mut next = target.clone();
            next.extend_from_slice(&path[k + 1..]);
            if next == path {
                return module;
            }
            path = next;
        }
        join(&path)
    }
}

/// Whether `toks[i..]` is `#[cfg(test)]` followed, past other attributes and `pub(...)`,
/// by `mod`: the index of that `mod`.
fn test_module_at(toks: &[(Tok, usize)], i: usize) -> Option<usize> {
    let attribute = [
        Tok::Punct('#'),
        Tok::Punct('['),
        Tok::Ident("cfg".into()),
        Tok::Punct('('),
        Tok::Ident("test".into()),
        Tok::Punct(')'),
        Tok::Punct(']'),
    ];
    let matches = toks.get(i..i + attribute.len())?;
    if matches.iter().map(|t| &t.0).ne(attribute.iter()) {
        return None;
    }
    let mut j = i + attribute.len();
    loop {
        match &toks.get(j)?.0 {
            Tok::Punct('#') => {
                // Another attribute: past its closing bracket.
                let mut open = 0;
                loop {
                    j += 1;
                    match toks.get(j)?.0 {
                        Tok::Punct('[') => open += 1,
                        Tok::Punct(']') if open == 1 => break,
                        Tok::Punct(']') => open -= 1,
                        _ => {}
                    }
                }
                j += 1;
            }
            Tok::Punct('(') | Tok::Punct(')') => j += 1,
            Tok::Ident(w) if matches!(w.as_str(), "pub" | "crate" | "super" | "self" | "in") => {
                j += 1
            }
            Tok::Ident(w) if w == "mod" => return Some(j),
            _ => return None,
        }
    }
}

/// Every reference in one file's text (`module` is the file's module), and the modules it
/// declares as test code (`#[cfg(test)] mod tests;`).
fn references_in(module: &[String], text: &str) -> (Vec<Reference>, Vec<Vec<String>>) {
    let toks = tokens(text);
    let mut out = Vec::new();
    let mut test_files = Vec::new();
    // Inline modules open at a brace depth: (name, depth inside its braces, test code).
    let mut inline: Vec<(String, usize, bool)> = Vec::new();
    let mut test_mods: BTreeSet<usize> = BTreeSet::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < toks.len() {
        let inside = || {
            let mut m = module.to_vec();
            m.extend(inline.iter().map(|(n, _, _)| n.clone()));
            m
        };
        let test = inline.iter().any(|&(_, _, t)| t);
        if let Some(at) = test_module_at(&toks, i) {
            test_mods.insert(at);
        }
        match &toks[i].0 {
            Tok::Punct('{') => depth += 1,
            Tok::Punct('}') => {
                if inline.last().is_some_and(|&(_, d, _)| d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
            }
            Tok::Ident(w) if w == "mod" => {
                let is_test = test || test_mods.contains(&i);
                match (toks.get(i + 1), toks.get(i + 2)) {
                    (Some((Tok::Ident(name), _)), Some((Tok::Punct('{'), _))) => {
                        inline.push((name.clone(), depth + 1, is_test));
                    }
                    (Some((Tok::Ident(name), _)), Some((Tok::Punct(';'), _))) if is_test => {
                        let mut m = inside();
                        m.push(name.clone());
                        test_files.push(m);
                    }
                    _ => {}
                }
            }
            Tok::Ident(w) if w == "use" => {
                let (leaves, next) = use_tree(&toks, i + 1, &[]);
                let here = inside();
                for leaf in leaves {
                    out.push(Reference {
                        inside: here.clone(),
                        segments: leaf.segments,
                        name: leaf.name,
                        from_use: true,
                        test,
                        line: toks[i].1,
                    });
                }
                i = next.max(i + 1);
                continue;
            }
            Tok::Ident(w)
                if matches!(w.as_str(), "crate" | "super" | "self" | LIBRARY)
                    && toks.get(i + 1).map(|t| &t.0) == Some(&Tok::PathSep)
                    && (i == 0 || toks[i - 1].0 != Tok::PathSep) =>
            {
                let (leaves, next) = use_tree(&toks, i, &[]);
                let here = inside();
                for leaf in leaves {
                    out.push(Reference {
                        inside: here.clone(),
                        segments: leaf.segments,
                        name: None,
                        from_use: false,
                        test,
                        line: toks[i].1,
                    });
                }
                i = next.max(i + 1);
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    (out, test_files)
}

/// A reference as a path from the root, or `None` when it leaves the crate (`std::...`).
fn absolute(modules: &BTreeSet<String>, r: &Reference) -> Option<Vec<String>> {
    let first = r.segments.first()?;
    let mut base = match first.as_str() {
        "crate" | LIBRARY => Vec::new(),
        "self" => r.inside.clone(),
        "super" => {
            let mut m = r.inside.clone();
            let supers = r.segments.iter().take_while(|s| *s == "super").count();
            for _ in 0..supers {
                m.pop()?;
            }
            m.extend_from_slice(&r.segments[supers..]);
            return Some(m);
        }
        _ => {
            // A bare name in a `use` is a child module of where it stands, or an extern crate.
            let mut child = r.inside.clone();
            child.push(first.clone());
            if !r.from_use || !modules.contains(&join(&child)) {
                return None;
            }
            r.inside.clone()
        }
    };
    let skip = usize::from(matches!(first.as_str(), "crate" | "self" | LIBRARY));
    base.extend_from_slice(&r.segments[skip..]);
    Some(base)
}

/// A circle of imports among the children of one folder.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Circle {
    /// The folder (`""` for the top level).
    pub folder: String,
    /// Its children in the circle, sorted by name.
    pub members: Vec<String>,
    /// The imports that make it, as `from -> to (file:line)`.
    pub edges: Vec<String>,
}

impl Graph {
    /// The children of the folder `parent` (modules one level down).
    fn children(&self, parent: &[String]) -> Vec<String> {
        let mut out: BTreeSet<String> = BTreeSet::new();
        for name in self.modules.iter().filter(|m| !m.is_empty()) {
            let path: Vec<&str> = name.split("::").collect();
            if path.len() > parent.len() && path[..parent.len()] == *parent {
                out.insert(path[parent.len()].to_string());
            }
        }
        out.into_iter().collect()
    }

    /// Every import circle: for each folder, the imports between its children (a child
    /// standing for everything below it), grouped in strongly connected components. An
    /// import between a folder's own `mod.rs` and its children does not count: the folder
    /// declares and re-exports them; nor does test code's.
    pub fn circles(&self) -> Vec<Circle> {
        let mut folders: BTreeSet<Vec<String>> = BTreeSet::new();
        folders.insert(Vec::new());
        for name in self.modules.iter().filter(|m| !m.is_empty()) {
            let path: Vec<String> = name.split("::").map(str::to_string).collect();
            for k in 1..path.len() {
                folders.insert(path[..k].to_vec());
            }
        }
        let mut out = Vec::new();
        for folder in folders {
            let nodes = self.children(&folder);
            let mut edges: BTreeMap<(usize, usize), String> = BTreeMap::new();
            for imp in self.imports.iter().filter(|i| !i.test) {
                let (Some(a), Some(b)) = (child_of(&folder, &imp.from), child_of(&folder, &imp.to))
                else {
                    continue;
                };
                if a == b {
                    continue;
                }
                let (Some(ia), Some(ib)) = (
                    nodes.iter().position(|n| *n == a),
                    nodes.iter().position(|n| *n == b),
                ) else {
                    continue;
                };
                edges
                    .entry((ia, ib))
                    .or_insert_with(|| format!("{} -> {} ({})", imp.from, imp.to, imp.at));
            }
            for component in strongly_connected(nodes.len(), &edges) {
                if component.len() < 2 {
                    continue;
                }
                let mut members: Vec<String> =
                    component.iter().map(|&k| nodes[k].clone()).collect();
                members.sort();
                let lines = edges
                    .iter()
                    .filter(|((a, b), _)| component.contains(a) && component.contains(b))
                    .map(|(_, at)| at.clone())
                    .collect();
                out.push(Circle {
                    folder: join(&folder),
                    members,
                    edges: lines,
                });
            }
        }
        out.sort();
        out
    }
}

/// The child of `folder` that `module` lies in, or `None` when it is the folder itself or
/// outside it.
fn child_of(folder: &[String], module: &str) -> Option<String> {
    let path: Vec<&str> = module.split("::").filter(|s| !s.is_empty()).collect();
    (path.len() > folder.len() && path[..folder.len()] == *folder)
        .then(|| path[folder.len()].to_string())
}

/// Tarjan's strongly connected components of a graph on `n` nodes.
fn strongly_connected(n: usize, edges: &BTreeMap<(usize, usize), String>) -> Vec<Vec<usize>> {
    struct State {
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(v: usize, adj: &[Vec<usize>], s: &mut State) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        for &w in &adj[v] {
            match s.index[w] {
                None => {
                    visit(w, adj, s);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                Some(_) => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack[w] = false;
                component.push(w);
                if w == v {
                    break;
                }
            }
            s.out.push(component);
        }
    }
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in edges.keys() {
        adj[a].push(b);
    }
    let mut s = State {
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if s.index[v].is_none() {
            visit(v, &adj, &mut s);
        }
    }
    s.out
}
