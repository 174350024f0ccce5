//! The layers of both crates, checked: a module may use only modules of the layers below its
//! own (docs/layout.md). Every `crate::…` and `super::…` path in the code (comments left out)
//! is resolved to the top-level module it names; one that points to the same or a higher rank
//! is a back-reference. Every one is listed by
//! `cargo test --release --workspace --features flex,wgpu --test it -- layers:: --nocapture`.

use std::path::{Path, PathBuf};

/// The library's top-level modules, bottom-up, each with its layer.
const MTLRP: &[(&str, &str)] = &[
    ("error", "leaf"),
    ("stats", "leaf"),
    ("io", "leaf"),
    ("plot", "leaf"),
    ("progress", "leaf"),
    ("config", "leaf"),
    ("dataset", "data"),
    ("sim", "simulation"),
    ("representation", "representation"),
    ("rl", "rl"),
    ("experiment", "experiment"),
];

/// The model crate's modules, bottom-up.
const MODEL: &[(&str, &str)] = &[
    ("values", "leaf"),
    ("device", "leaf"),
    ("init", "leaf"),
    ("limits", "leaf"),
    ("normalization", "leaf"),
    ("output", "leaf"),
    ("metrics", "leaf"),
    ("pairs", "batch"),
    ("batch", "batch"),
    ("gated", "networks"),
    ("linear", "networks"),
    ("encoder", "encoder"),
    // The one forward pass of the networks, an encoder's included (a population of one).
    ("population", "stacked encoders"),
    ("priors", "loss terms"),
    ("task_coherence", "loss terms"),
    ("loss", "loss"),
    ("first_layer", "training step"),
    // The snapshot of a training sits below training: the loop hands its observer snapshots.
    ("snapshot", "snapshots"),
    ("train", "training"),
    ("restarts", "restarts"),
    ("bench", "bench"),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a file below `src`: `src/rl/learn.rs` → [rl, learn], `src/rl/mod.rs` →
/// [rl], `src/lib.rs` → [].
fn module_path(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The code of a line without its comment (`//` outside a string literal; a `'"'` character
/// literal does not open a string).
fn code_of(line: &str) -> String {
    let line = line.replace("'\"'", "' '");
    let mut in_string = false;
    let bytes = line.as_bytes();
    for i in 0..bytes.len() {
        match bytes[i] {
            b'"' if i == 0 || bytes[i - 1] != b'\\' => in_string = !in_string,
            b'/' if !in_string && bytes.get(i + 1) == Some(&b'/') => return line[..i].to_string(),
            _ => {}
        }
    }
    line
}

fn ident(s: &str) -> String {
    s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
}

/// The first names of the paths of a `{…}` group (`{a::b, c::{d, e}, f}` → a, c, f), up to its
/// closing brace.
fn group_heads(group: &str) -> Vec<String> {
    let (mut heads, mut depth, mut expect) = (Vec::new(), 0, true);
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => break,
            '}' => depth -= 1,
            ',' if depth == 0 => expect = true,
            c if expect && depth == 0 && (c.is_alphanumeric() || c == '_') => {
                heads.push(ident(&group[i..]));
                expect = false;
            }
            _ => {}
        }
    }
    heads
}

/// The top-level modules that the paths in `code` name, each with its byte offset, resolving
/// `super::` against `module` (the module path of the file). `use crate::{a, b::c}` names a
/// and b.
fn referenced(code: &str, module: &[String]) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    let mut at = 0;
    while let Some(next) = [code[at..].find("crate::"), code[at..].find("super::")].into_iter().flatten().min() {
        let start = at + next;
        let is_crate = code[start..].starts_with("crate::");
        let boundary = start == 0 || !code[..start].ends_with(|c: char| c.is_alphanumeric() || c == '_');
        let mut tail = &code[start + 7..];
        if boundary {
            // super:: in a top-level module's own file is the crate root.
            let mut depth = module.len();
            if !is_crate {
                depth = depth.saturating_sub(1);
                while let Some(t) = tail.strip_prefix("super::") {
                    depth = depth.saturating_sub(1);
                    tail = t;
                }
            }
            if is_crate || depth == 0 {
                match tail.strip_prefix('{') {
                    Some(group) => found.extend(group_heads(group).into_iter().map(|h| (start, h))),
                    None => found.push((start, ident(tail))),
                }
            }
        }
        at = code.len() - tail.len();
    }
    found.retain(|(_, name)| !name.is_empty());
    found
}

/// Every back-reference of the crate at `src` with the module order `order`.
fn back_references(src: &Path, order: &[(&str, &str)]) -> Vec<String> {
    let rank = |m: &str| order.iter().position(|(name, _)| *name == m);
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.sort();
    let mut problems = Vec::new();
    for file in files {
        let module = module_path(src, &file);
        let Some(own) = module.first() else { continue }; // lib.rs declares the modules
        let Some(own_rank) = rank(own) else {
            problems.push(format!("{}: module `{own}` is in no layer", file.display()));
            continue;
        };
        let text = std::fs::read_to_string(&file).unwrap();
        // Whole files, so that a `use` over several lines is read as one.
        let code: String = text.lines().map(|l| code_of(l) + "\n").collect();
        for (offset, target) in referenced(&code, &module) {
            let line = code[..offset].matches('\n').count() + 1;
            match rank(&target) {
                Some(r) if r < own_rank || target == *own => {}
                Some(r) => problems.push(format!(
                    "{}:{line}: `{own}` ({}) uses `{target}` ({}, not below it)",
                    file.display(),
                    order[own_rank].1,
                    order[r].1
                )),
                // Names that are not modules (crate::Error, crate::Result, re-exports).
                None => {}
            }
        }
    }
    problems
}

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problems = back_references(&root.join("src"), MTLRP);
    // The binary's command line (src/cli, src/main.rs) sits above every layer.
    problems.retain(|p| !p.contains("/cli/") && !p.contains("main.rs"));
    problems.extend(back_references(&root.join("model/src"), MODEL));
    for p in &problems {
        println!("{p}");
    }
    assert!(problems.is_empty(), "{} back-references (listed above)", problems.len());
}

#[test]
fn the_checker_finds_back_references() {
    let module = vec!["rl".to_string(), "learn".to_string()];
    let names = |code: &str, module: &[String]| -> Vec<String> {
        referenced(code, module).into_iter().map(|(_, name)| name).collect()
    };
    assert_eq!(names("use crate::experiment::job::Job;", &module), ["experiment"]);
    assert_eq!(names("use super::super::plot::Labels;", &module), ["plot"]);
    assert_eq!(names("use super::saved::SavedAgent;", &module), Vec::<String>::new());
    assert_eq!(names("use crate::{config, io::write_json};", &module), ["config", "io"]);
    assert_eq!(
        names("use crate::{\n    config::{Method, Figure},\n    experiment,\n};", &module),
        ["config", "experiment"]
    );
    assert_eq!(names("let a = super::x(); let b = crate::sim::f();", &module), ["sim"]);
    assert_eq!(names(&code_of("let x = 1; // crate::experiment"), &module), Vec::<String>::new());
    assert_eq!(names(&code_of("let q = '\"'; crate::sim::f(); // crate::experiment"), &module), ["sim"]);
    let top = vec!["plot".to_string()];
    assert_eq!(names("use super::io::write_png;", &top), ["io"]);
}
