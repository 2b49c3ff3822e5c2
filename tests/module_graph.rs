//! The crate's structural rules (issue 30), checked on `src/` as it is: no file over 800
//! lines; no import circle, neither among the files (and sub-folders) of a folder nor among
//! the folders at the top level; nothing under `style/` imports the runtime, and the runtime
//! (the player, generic over `Content`) imports no content kind; nothing under
//! `render/` imports an offline stage (matte, parts, regress, correspond, rig) or calls
//! key-motion fitting (`keymotion::fit`). The imports are those of the code that ships: a
//! `#[cfg(test)]` module's imports are its tests', which may use any module (a test of the
//! mixture may run model selection on it). The imports are read from the text by
//! `support/rust_imports.rs`, whose reading is tested here on small crates with a known
//! answer.

#[path = "support/rust_imports.rs"]
mod rust_imports;

use std::collections::BTreeMap;
use std::path::Path;

use rust_imports::Graph;

/// The most lines a file under `src/` may have.
const MAX_LINES: usize = 800;

/// The stages `render/` may not import: it draws a prepared scene, and preparation is
/// offline work.
const OFFLINE_STAGES: &[&str] = &["matte", "parts", "regress", "correspond", "rig"];

/// Every `.rs` file under `dir`, as (path relative to `root` with `/`, text), sorted.
fn sources(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            sources(root, &path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            let rel = path.strip_prefix(root).unwrap();
            let rel: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            out.push((rel.join("/"), text));
        }
    }
}

/// Whether `module` is `top` or inside it.
fn under(module: &str, top: &str) -> bool {
    module == top || module.starts_with(&format!("{top}::"))
}

/// Every broken rule in `graph`, as a name and what shows it.
fn violations(graph: &Graph) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for (file, &lines) in &graph.lines {
        if lines > MAX_LINES {
            out.insert(
                format!("too long: {file}"),
                format!("{lines} lines (at most {MAX_LINES})"),
            );
        }
    }
    for circle in graph.circles() {
        let folder = if circle.folder.is_empty() {
            "the top level"
        } else {
            &circle.folder
        };
        out.insert(
            format!("circle in {folder}: {}", circle.members.join(", ")),
            circle.edges.join("; "),
        );
    }
    for imp in graph.imports.iter().filter(|i| !i.test) {
        if under(&imp.from, "style") && under(&imp.to, "runtime") {
            out.entry(format!(
                "style imports the runtime: {} -> runtime",
                imp.from
            ))
            .or_insert_with(|| format!("{} ({})", imp.to, imp.at));
        }
        if under(&imp.from, "runtime") && under(&imp.to, "content") {
            out.entry(format!(
                "the player names a content kind: {} -> content",
                imp.from
            ))
            .or_insert_with(|| format!("{} ({})", imp.to, imp.at));
        }
        if !under(&imp.from, "render") {
            continue;
        }
        let stage = OFFLINE_STAGES
            .iter()
            .find(|s| under(&imp.to, s))
            .map(|s| s.to_string())
            .or_else(|| under(&imp.to, "keymotion::fit").then(|| "keymotion::fit".into()));
        if let Some(stage) = stage {
            out.entry(format!(
                "render imports an offline stage: {} -> {stage}",
                imp.from
            ))
            .or_insert_with(|| format!("{} ({})", imp.to, imp.at));
        }
    }
    out
}

#[test]
fn src_keeps_the_structural_rules() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &root, &mut files);
    assert!(
        files.len() > 100,
        "read only {} files under {}",
        files.len(),
        root.display()
    );
    let graph = Graph::from_sources(&files);
    let found = violations(&graph);
    let broken: Vec<String> = found
        .iter()
        .map(|(k, why)| format!("{k}\n    {why}"))
        .collect();
    assert!(
        broken.is_empty(),
        "{} broken rule(s) under src/:\n{}",
        broken.len(),
        broken.join("\n")
    );
    eprintln!(
        "{} modules, {} imports, no rule broken",
        graph.modules.len(),
        graph.imports.len()
    );
}

/// A crate from `(path under src/, text)` pairs.
fn crate_of(files: &[(&str, &str)]) -> Graph {
    let files: Vec<(String, String)> = files
        .iter()
        .map(|(p, t)| (p.to_string(), t.to_string()))
        .collect();
    Graph::from_sources(&files)
}

/// The imports of `graph` as `from -> to`.
fn pairs(graph: &Graph) -> Vec<String> {
    graph
        .imports
        .iter()
        .map(|i| format!("{} -> {}", i.from, i.to))
        .collect()
}

#[test]
fn use_trees_crate_and_super_paths_are_read() {
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        ("a/mod.rs", "pub mod x;\npub mod y;\n"),
        (
            "a/x.rs",
            "use crate::b::{c::{self, Deep}, d as e};\nuse std::fmt;\n\
             fn f() { super::y::go(); crate::b::c::Thing::<u8>::new(); }\n",
        ),
        ("a/y.rs", "pub fn go() {}\n"),
        ("b/mod.rs", "pub mod c;\npub mod d;\n"),
        ("b/c.rs", "pub struct Thing;\n"),
        (
            "b/d.rs",
            "use self::inner::X;\nmod inner { pub struct X; }\n",
        ),
        ("main.rs", "mod cli;\n"),
        (
            "cli/mod.rs",
            "use inbetween::a::x;\nuse crate::cli::run::go;\n",
        ),
        ("cli/run.rs", "pub fn go() {}\n"),
    ]);
    assert_eq!(
        pairs(&g),
        [
            "a::x -> a::y",
            "a::x -> b::c",
            "a::x -> b::d",
            "cli -> a::x",
            "cli -> cli::run",
        ]
    );
    assert_eq!(
        g.imports[0].at, "a/x.rs:3",
        "the line of the first reference"
    );
    assert_eq!(g.lines["a/x.rs"], 3);
}

#[test]
fn comments_strings_and_literals_are_not_imports() {
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        (
            "a.rs",
            "// use crate::b;\n/* crate::b /* nested */ crate::b */\n/// [`crate::b`]\n\
             const S: &str = \"crate::b::x \\\" crate::b\";\nconst R: &str = r##\"crate::b \"# crate::b\"##;\n\
             const C: char = '\"'; const Q: char = '\\''; fn f<'a>(x: &'a str) -> &'a str { x }\n\
             const B: &[u8] = br\"crate::b\"; const N: u32 = 1_000;\n",
        ),
        ("b.rs", "pub fn f() {}\n"),
    ]);
    assert_eq!(pairs(&g), Vec::<String>::new(), "nothing real imports b");
    // The same file with one real path after the literals: it is found on its line.
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        (
            "a.rs",
            "const C: char = '\"';\nconst S: &str = \"two\nlines\";\nfn f() { crate::b::f() }\n",
        ),
        ("b.rs", "pub fn f() {}\n"),
    ]);
    assert_eq!(pairs(&g), ["a -> b"]);
    assert_eq!(g.imports[0].at, "a.rs:4");
}

#[test]
fn inline_modules_move_super_and_re_exports_lead_to_their_source() {
    let g = crate_of(&[
        ("lib.rs", "pub mod s;\npub mod t;\n"),
        (
            "s/mod.rs",
            "mod load;\nmod kinds;\npub use load::parse;\npub use crate::t::Cycle;\n",
        ),
        (
            "s/load.rs",
            "pub fn parse() {}\n#[cfg(test)]\nmod tests {\n    use super::super::kinds::K;\n}\n",
        ),
        ("s/kinds.rs", "pub struct K;\n"),
        ("t/mod.rs", "mod step;\npub use step::Cycle;\n"),
        ("t/step.rs", "pub enum Cycle { A }\n"),
        (
            "u.rs",
            "fn f() { let _ = crate::s::Cycle::A; crate::s::parse(); }\n",
        ),
    ]);
    let p = pairs(&g);
    assert!(
        p.contains(&"s::load -> s::kinds".to_string()),
        "super::super from the file's tests is the folder: {p:?}"
    );
    assert!(
        p.contains(&"u -> t::step".to_string()),
        "Cycle comes from t::step through two re-exports: {p:?}"
    );
    assert!(p.contains(&"u -> s::load".to_string()), "{p:?}");
    assert!(!p.iter().any(|x| x.starts_with("u -> s ")), "{p:?}");
}

#[test]
fn circles_are_found_in_each_folder_and_at_the_top() {
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\npub mod c;\n"),
        (
            "a/mod.rs",
            "mod x;\nmod y;\nmod z;\npub use x::X;\npub use y::Y;\n",
        ),
        ("a/x.rs", "pub struct X;\nuse super::y::Y;\n"),
        ("a/y.rs", "pub struct Y;\nuse super::z::Z;\n"),
        ("a/z.rs", "pub struct Z;\nfn f() { let _ = super::x::X; }\n"),
        ("b.rs", "use crate::c::C;\npub struct B;\n"),
        ("c/mod.rs", "pub mod d;\npub use d::C;\n"),
        ("c/d.rs", "pub struct C;\nfn f() { let _ = crate::b::B; }\n"),
    ]);
    let circles = g.circles();
    let named: Vec<String> = circles
        .iter()
        .map(|c| format!("{}: {}", c.folder, c.members.join(" ")))
        .collect();
    assert_eq!(named, [": b c", "a: x y z"]);
    assert_eq!(
        circles[0].edges,
        ["b -> c::d (b.rs:1)", "c::d -> b (c/d.rs:2)"]
    );
    // A folder's mod.rs importing its own files is no circle; nor is a one-way chain.
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\n"),
        (
            "a/mod.rs",
            "mod x;\nmod y;\npub use x::X;\npub struct Top;\n",
        ),
        ("a/x.rs", "pub struct X;\nuse super::{Top, y::Y};\n"),
        ("a/y.rs", "pub struct Y;\n"),
    ]);
    assert_eq!(g.circles(), []);
}

#[test]
fn each_rule_names_what_breaks_it() {
    let long = "fn f() {}\n".repeat(MAX_LINES + 1);
    let g = crate_of(&[
        (
            "lib.rs",
            "pub mod keymotion;\npub mod matte;\npub mod render;\npub mod runtime;\npub mod style;\n",
        ),
        ("keymotion/mod.rs", "pub mod fit;\npub mod spline;\n"),
        ("keymotion/fit.rs", "pub fn fit() {}\n"),
        ("keymotion/spline.rs", "pub fn eval() {}\n"),
        ("matte.rs", "pub fn cut() {}\n"),
        ("render/mod.rs", "pub mod draw;\n"),
        (
            "render/draw.rs",
            "use crate::keymotion::{fit::fit, spline::eval};\nfn f() { crate::matte::cut() }\n",
        ),
        ("runtime.rs", "pub struct Sink;\n"),
        ("style.rs", "use crate::runtime::Sink;\n"),
        ("long.rs", &long),
    ]);
    let found: Vec<String> = violations(&g).into_keys().collect();
    assert_eq!(
        found,
        [
            "render imports an offline stage: render::draw -> keymotion::fit",
            "render imports an offline stage: render::draw -> matte",
            "style imports the runtime: style -> runtime",
            "too long: long.rs",
        ]
    );
}

#[test]
fn test_modules_are_marked_and_make_no_circle() {
    let g = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        (
            "a/mod.rs",
            "pub fn f() {}\n#[cfg(test)]\n#[allow(dead_code)]\npub(crate) mod tests;\n",
        ),
        ("a/tests.rs", "use crate::b::g;\n"),
        (
            "b.rs",
            "pub fn g() { crate::a::f() }\n#[cfg(test)]\nmod tests {\n    use crate::a::f;\n}\n\
             #[cfg(test)]\nmod more {\n    mod deeper {\n        fn h() { crate::a::tests::k() }\n    }\n}\n",
        ),
    ]);
    let marked: Vec<String> = g
        .imports
        .iter()
        .map(|i| format!("{} -> {} {} {}", i.from, i.to, i.at, i.test))
        .collect();
    assert_eq!(
        marked,
        [
            "a::tests -> b a/tests.rs:1 true",
            "b -> a b.rs:1 false",
            "b -> a::tests b.rs:9 true",
        ]
    );
    assert_eq!(g.circles(), []);
}
