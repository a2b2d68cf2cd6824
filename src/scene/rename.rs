//! Renaming branches in a scene file's text: the names' string literals replaced, every other
//! byte of the file as it was (comments, layout, numbers as written).

use super::load::parse_scene;
use super::locate::ValuePositions;
use super::{Scene, SceneError};

/// Why branches could not be renamed.
#[derive(Debug, thiserror::Error)]
pub enum RenameError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("{file}: there is no branch {branch} (the scene has {count}: {names})")]
    NoBranch {
        file: String,
        branch: String,
        count: usize,
        names: String,
    },
    #[error("{file}: the new name of branch {branch} is empty or holds a control character")]
    BadName { file: String, branch: usize },
    #[error("{file}: branches {first} and {second} would both be called {name:?}")]
    Duplicate {
        file: String,
        first: usize,
        second: usize,
        name: String,
    },
    #[error(
        "{file}:{line}:{col}: branch {branch}'s name is not a plain string literal; rename it in \
         an editor"
    )]
    NotPlain {
        file: String,
        line: usize,
        col: usize,
        branch: usize,
    },
}

/// The branch `key` names in `scene`: its index, else its (unique) name.
pub fn branch_index(scene: &Scene, key: &str) -> Option<usize> {
    if let Ok(b) = key.parse::<usize>() {
        return (b < scene.branches.len()).then_some(b);
    }
    let mut named = (0..scene.branches.len()).filter(|&b| scene.branches[b].name == key);
    match (named.next(), named.next()) {
        (Some(b), None) => Some(b),
        _ => None,
    }
}

/// `text` (a scene file, `file` naming it) with the branches of `renames` (a branch's index
/// or name, its new name) renamed. The result parses to the same scene but for those names;
/// no two branches may end with one name.
pub fn rename_branches(
    text: &str,
    file: &str,
    renames: &[(String, String)],
) -> Result<String, RenameError> {
    let scene = parse_scene(text, file)?.scene;
    let mut names: Vec<String> = scene.branches.iter().map(|b| b.name.clone()).collect();
    let mut edits = Vec::new();
    for (key, new) in renames {
        let branch = branch_index(&scene, key).ok_or_else(|| RenameError::NoBranch {
            file: file.into(),
            branch: key.clone(),
            count: scene.branches.len(),
            names: scene
                .branches
                .iter()
                .enumerate()
                .map(|(b, x)| format!("{b} {:?}", x.name))
                .collect::<Vec<_>>()
                .join(", "),
        })?;
        if new.is_empty() || new.chars().any(char::is_control) {
            return Err(RenameError::BadName {
                file: file.into(),
                branch,
            });
        }
        names[branch] = new.clone();
        edits.push((branch, new));
    }
    for (first, a) in names.iter().enumerate() {
        if let Some(second) = names[first + 1..].iter().position(|b| b == a) {
            return Err(RenameError::Duplicate {
                file: file.into(),
                first,
                second: first + 1 + second,
                name: a.clone(),
            });
        }
    }
    let positions = ValuePositions::scan(text);
    let mut spans = Vec::new();
    for (branch, new) in edits {
        let at = positions
            .get(&format!("branches[{branch}].name"))
            .expect("a parsed scene's every branch name was scanned");
        let not_plain = || RenameError::NotPlain {
            file: file.into(),
            line: at.line,
            col: at.col,
            branch,
        };
        let start = byte_offset(text, at.line, at.col).ok_or_else(not_plain)?;
        let end = plain_string_end(text, start).ok_or_else(not_plain)?;
        let literal = ron::to_string(new).expect("a string always serialises to RON");
        spans.push((start, end, literal));
    }
    spans.sort_by_key(|&(start, _, _)| std::cmp::Reverse(start));
    let mut out = text.to_string();
    for (start, end, literal) in spans {
        out.replace_range(start..end, &literal);
    }
    let renamed = parse_scene(&out, file)?.scene;
    if let Some(branch) = (0..names.len()).find(|&b| renamed.branches[b].name != names[b]) {
        let at = positions.locate(&format!("branches[{branch}].name"));
        return Err(RenameError::NotPlain {
            file: file.into(),
            line: at.line,
            col: at.col,
            branch,
        });
    }
    Ok(out)
}

/// The byte offset of 1-based `line` and `col` (in chars) in `text`.
fn byte_offset(text: &str, line: usize, col: usize) -> Option<usize> {
    let line_start = if line == 1 {
        0
    } else {
        text.match_indices('\n').nth(line - 2)?.0 + 1
    };
    let (offset, _) = text[line_start..].char_indices().nth(col - 1)?;
    Some(line_start + offset)
}

/// The end (exclusive) of the `"..."` literal starting at `start`, escapes skipped; `None` if
/// none starts there (a raw string, say).
fn plain_string_end(text: &str, start: usize) -> Option<usize> {
    let rest = text.get(start..)?;
    let mut chars = rest.char_indices();
    if chars.next()?.1 != '"' {
        return None;
    }
    while let Some((i, c)) = chars.next() {
        match c {
            '\\' => {
                chars.next()?;
            }
            '"' => return Some(start + i + 1),
            _ => {}
        }
    }
    None
}
