//! The modules' layering (issue 21): each top-level module of `src/` uses only the modules
//! declared below it in [`ORDER`], so that no two depend on each other. The uses are read from
//! the source itself: every `crate::X` path (in the command line, the binary's, every
//! `angioscope::X`) and every `super::` path that climbs out of its top-level module, in code;
//! comments and string literals are skipped. A use against the order fails here with the file
//! it is in.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The top-level modules, lowest first: each may use only those before it. `cli` is the
/// binary (`src/main.rs` and `src/cli/`), above the whole library.
const ORDER: &[&str] = &[
    "budget",
    "geometry",
    "volume",
    "io",
    "scene",
    "field",
    "fit",
    "segment",
    "reconstruct",
    "analysis",
    "phantom",
    "import",
    "render",
    "navigation",
    "record",
    "app",
    "cli",
];

/// One use of a top-level module by another: the user, the used, and the file it is in.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Use {
    from: String,
    to: String,
    file: PathBuf,
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The top-level modules `src/` holds: its files but `lib.rs` and `main.rs`, and its folders.
fn top_level_modules() -> BTreeSet<String> {
    std::fs::read_dir(src())
        .unwrap()
        .filter_map(|entry| {
            let path = entry.unwrap().path();
            let name = path.file_name()?.to_str()?.to_string();
            if path.is_dir() {
                Some(name)
            } else {
                let stem = name.strip_suffix(".rs")?;
                (stem != "lib" && stem != "main").then(|| stem.to_string())
            }
        })
        .collect()
}

/// The module path of the file `relative` to `src/`: `io/volume/mod.rs` is `["io", "volume"]`;
/// `main.rs` is the command line's root, taken as `cli`'s.
fn module_path(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative
        .with_extension("")
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    if parts == ["main"] {
        parts = vec!["cli".into()];
    }
    parts
}

/// `text` with its comments and the contents of its string and character literals blanked
/// (each replaced by spaces, newlines kept), so that only code is read.
fn code_only(text: &str) -> Vec<char> {
    let c: Vec<char> = text.chars().collect();
    let mut out = c.clone();
    let blank = |out: &mut Vec<char>, from: usize, to: usize| {
        for ch in &mut out[from..to.min(c.len())] {
            if *ch != '\n' {
                *ch = ' ';
            }
        }
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            let end = (i..c.len()).find(|&j| c[j] == '\n').unwrap_or(c.len());
            blank(&mut out, i, end);
            i = end;
        } else if c[i] == '/' && next == Some('*') {
            let (mut depth, mut j) = (1, i + 2);
            while j < c.len() && depth > 0 {
                if c[j] == '/' && c.get(j + 1) == Some(&'*') {
                    depth += 1;
                    j += 2;
                } else if c[j] == '*' && c.get(j + 1) == Some(&'/') {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if c[i] == 'r'
            && (i == 0 || !ident(c[i - 1]))
            && matches!(next, Some('"') | Some('#'))
        {
            // A raw string, r"..." or r#"..."#.
            let hashes = (i + 1..c.len()).take_while(|&j| c[j] == '#').count();
            let open = i + 1 + hashes;
            if c.get(open) != Some(&'"') {
                i += 1;
                continue;
            }
            let mut j = open + 1;
            while j < c.len() && !(c[j] == '"' && (1..=hashes).all(|h| c.get(j + h) == Some(&'#')))
            {
                j += 1;
            }
            blank(&mut out, open + 1, j);
            i = j + 1 + hashes;
        } else if c[i] == '"' {
            let mut j = i + 1;
            while j < c.len() && c[j] != '"' {
                j += if c[j] == '\\' { 2 } else { 1 };
            }
            blank(&mut out, i + 1, j);
            i = j + 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\''), or a lifetime or label ('a), left as it is.
            if next == Some('\\') {
                let end = (i + 3..c.len()).find(|&j| c[j] == '\'').unwrap_or(c.len());
                blank(&mut out, i + 1, end);
                i = end + 1;
            } else if c.get(i + 2) == Some(&'\'') {
                blank(&mut out, i + 1, i + 2);
                i += 3;
            } else {
                i += 1;
            }
        } else {
            i += 1;
        }
    }
    out
}

/// The first name of each path at `at` in `code`: one for `name::...`, one per item for a
/// group `{a::b, c, ...}`.
fn heads(code: &[char], mut at: usize) -> Vec<String> {
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let skip_space = |mut i: usize| {
        while i < code.len() && code[i].is_whitespace() {
            i += 1;
        }
        i
    };
    let read_ident = |i: usize| {
        let end = (i..code.len())
            .find(|&j| !ident(code[j]))
            .unwrap_or(code.len());
        code[i..end].iter().collect::<String>()
    };
    at = skip_space(at);
    if code.get(at) != Some(&'{') {
        return vec![read_ident(at)];
    }
    let (mut out, mut depth, mut i, mut item_start) = (Vec::new(), 0, at, true);
    while i < code.len() {
        match code[i] {
            '{' => {
                depth += 1;
                item_start = depth == 1;
            }
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => item_start = true,
            ch if item_start && ident(ch) => {
                let name = read_ident(i);
                i += name.len();
                out.push(name);
                item_start = false;
                continue;
            }
            ch if !ch.is_whitespace() => item_start = false,
            _ => {}
        }
        i += 1;
    }
    out
}

/// Where `word` starts in `code` as a whole word (not inside a longer name).
fn occurrences(code: &[char], word: &str) -> Vec<usize> {
    let w: Vec<char> = word.chars().collect();
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    (0..code.len().saturating_sub(w.len() - 1))
        .filter(|&i| code[i..i + w.len()] == w[..] && (i == 0 || !ident(code[i - 1])))
        .collect()
}

/// How many inline modules (`mod name { ... }`) enclose each position of `code`.
fn inline_depths(code: &[char]) -> Vec<usize> {
    let mut depths = vec![0; code.len() + 1];
    let mut stack: Vec<bool> = Vec::new();
    for i in 0..code.len() {
        match code[i] {
            '{' => {
                // `mod name {`: the two words before the brace.
                let before: String = code[i.saturating_sub(200)..i].iter().collect();
                let words: Vec<&str> = before.split_whitespace().rev().take(2).collect();
                stack.push(
                    words.len() == 2
                        && words[1] == "mod"
                        && words[0].chars().all(|c| c.is_alphanumeric() || c == '_'),
                );
            }
            '}' => {
                stack.pop();
            }
            _ => {}
        }
        depths[i + 1] = stack.iter().filter(|&&m| m).count();
    }
    depths
}

/// The top-level modules the code of a file at `module` (its module path) names: by
/// `prefix::` (`crate` or `angioscope`), and by `super::` climbing to the crate's root.
fn used_modules(code: &[char], module: &[String], prefixes: &[&str]) -> BTreeSet<String> {
    let mut used = BTreeSet::new();
    for prefix in prefixes {
        let word = format!("{prefix}::");
        for at in occurrences(code, &word) {
            used.extend(heads(code, at + word.len()));
        }
    }
    let depths = inline_depths(code);
    let supers = occurrences(code, "super::");
    for &at in &supers {
        // Only the first `super::` of a chain.
        if at >= 7 && code[at - 7..at].iter().collect::<String>() == "super::" {
            continue;
        }
        let mut end = at;
        let mut climbs = 0;
        while code[end..].starts_with(&['s', 'u', 'p', 'e', 'r', ':', ':']) {
            climbs += 1;
            end += 7;
        }
        if module.len() + depths[at] == climbs {
            used.extend(heads(code, end));
        }
    }
    used
}

/// Every use of one top-level module by another in `src/`.
fn uses() -> Vec<Use> {
    let modules = top_level_modules();
    let mut out = BTreeSet::new();
    for file in rust_files(&src()) {
        let relative = file.strip_prefix(src()).unwrap().to_path_buf();
        let module = module_path(&relative);
        if module == ["lib"] {
            continue;
        }
        let from = module[0].clone();
        let prefixes: &[&str] = if from == "cli" {
            &["angioscope"]
        } else {
            &["crate"]
        };
        let code = code_only(&std::fs::read_to_string(&file).unwrap());
        for to in used_modules(&code, &module, prefixes) {
            if to != from && modules.contains(&to) {
                out.insert(Use {
                    from: from.clone(),
                    to,
                    file: Path::new("src").join(&relative),
                });
            }
        }
    }
    out.into_iter().collect()
}

/// The uses as `user -> used, used, ...` lines, for messages.
fn graph(uses: &[Use]) -> String {
    let mut by: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for u in uses {
        by.entry(&u.from).or_default().insert(&u.to);
    }
    by.iter()
        .map(|(from, to)| {
            format!(
                "  {from} -> {}\n",
                to.iter().copied().collect::<Vec<_>>().join(", ")
            )
        })
        .collect()
}

#[test]
fn the_order_names_every_top_level_module_once() {
    let declared: BTreeSet<String> = ORDER.iter().map(|m| m.to_string()).collect();
    assert_eq!(
        declared.len(),
        ORDER.len(),
        "a module is named twice in ORDER"
    );
    assert_eq!(
        declared,
        top_level_modules(),
        "ORDER must name every top-level module of src/ (a new one needs its place)"
    );
    assert_eq!(
        ORDER.last(),
        Some(&"cli"),
        "the command line stays at the top"
    );
}

#[test]
fn modules_use_only_the_modules_below_them() {
    let rank = |m: &str| ORDER.iter().position(|o| *o == m).unwrap();
    let uses = uses();
    let wrong: Vec<String> = uses
        .iter()
        .filter(|u| rank(&u.to) >= rank(&u.from))
        .map(|u| {
            format!(
                "  {}: {} uses {}, which is not below it",
                u.file.display(),
                u.from,
                u.to
            )
        })
        .collect();
    assert!(
        wrong.is_empty(),
        "uses against the layering (ORDER, lowest first: {}):\n{}\nall uses:\n{}",
        ORDER.join(", "),
        wrong.join("\n"),
        graph(&uses)
    );
}

#[test]
fn the_reader_finds_uses_in_code_only() {
    let text = r##"
        use crate::{alpha::One, beta, gamma::{x, y}};
        use super::super::delta::Two;
        use super::epsilon;
        // crate::comment
        /* crate::block /* nested crate::deeper */ */
        let s = "crate::string"; let c = '"'; let l: &'static str = "x";
        let r = r#"crate::raw"#;
        fn f() { crate::zeta::g(); }
        mod tests { use super::super::eta; use super::super::super::theta; }
    "##;
    let code = code_only(text);
    let module = vec!["top".to_string(), "inner".to_string()];
    let used = used_modules(&code, &module, &["crate"]);
    let expected: BTreeSet<String> = ["alpha", "beta", "gamma", "delta", "zeta", "theta"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(used, expected);
}
