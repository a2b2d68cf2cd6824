//! Where each value of a RON text starts, by its path (`branches[2].sections[5].tangent`).
//!
//! ron reports positions for syntax and serde errors only; once a [`super::Scene`] is
//! deserialised, nothing remembers where its values were written. The semantic checks of
//! `docs/scene-format.md` still have to name a line and column, so this is the project's own
//! small structural scanner over the text. It understands just enough RON to track nesting:
//! comments (`//`, nested `/* */`), strings with escapes, raw strings `r#"..."#`, byte strings,
//! chars, identifiers, numbers, and the brackets `( ) [ ] { }`. It never panics and never fails:
//! on malformed text it records what it can.
//!
//! Paths: the top-level value is `""`; a struct field appends `.name` (no dot at the top
//! level); an element of a list or tuple appends `[i]`; `Some(x)` gives `x` the path of the
//! option itself. Maps are skipped. Lines and columns count from 1, columns in chars, as ron's.

use std::collections::HashMap;

/// A line and column in a text, both from 1; columns count chars.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    pub line: usize,
    pub col: usize,
}

impl Position {
    /// The start of the text, the fallback when nothing better is known.
    pub const START: Position = Position { line: 1, col: 1 };
}

/// The start position of every value in a RON text, by path.
#[derive(Clone, Debug, Default)]
pub struct ValuePositions {
    by_path: HashMap<String, Position>,
}

impl ValuePositions {
    /// Scans `text`; never panics.
    pub fn scan(text: &str) -> Self {
        let tokens = lex(text);
        let mut scanner = Scanner {
            tokens: &tokens,
            next: 0,
            found: ValuePositions::default(),
        };
        while scanner.next < tokens.len() {
            let before = scanner.next;
            scanner.value(String::new(), 0);
            if scanner.next == before {
                // A stray closing bracket at the top level.
                scanner.next += 1;
            }
        }
        scanner.found
    }

    /// Where the value at `path` starts, if it was seen.
    pub fn get(&self, path: &str) -> Option<Position> {
        self.by_path.get(path).copied()
    }

    /// Where the value at `path` starts, else its nearest enclosing value that was seen
    /// (`a.b[3].c` falls back to `a.b[3]`, then `a.b`, then `a`), else 1:1.
    pub fn locate(&self, path: &str) -> Position {
        let mut path = path;
        loop {
            if let Some(p) = self.get(path) {
                return p;
            }
            match path.rfind(['.', '[']) {
                Some(cut) => path = &path[..cut],
                None => return self.get("").unwrap_or(Position::START),
            }
        }
    }

    fn record(&mut self, path: &str, at: Position) {
        self.by_path.entry(path.to_owned()).or_insert(at);
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Open(char),
    Close,
    Colon,
    Comma,
    Ident(String),
    /// A number, string, char, or any other character.
    Atom,
}

#[derive(Clone, Debug)]
struct Token {
    kind: Kind,
    at: Position,
}

/// A char cursor over the text that tracks line and column.
struct Cursor<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    ahead: Vec<char>,
    pos: Position,
}

impl<'a> Cursor<'a> {
    fn new(text: &'a str) -> Self {
        Cursor {
            chars: text.chars().peekable(),
            ahead: Vec::new(),
            pos: Position::START,
        }
    }

    /// The char `n` places ahead (0 = next), if any.
    fn peek(&mut self, n: usize) -> Option<char> {
        while self.ahead.len() <= n {
            self.ahead.push(self.chars.next()?);
        }
        Some(self.ahead[n])
    }

    fn bump(&mut self) -> Option<char> {
        let c = if self.ahead.is_empty() {
            self.chars.next()?
        } else {
            self.ahead.remove(0)
        };
        if c == '\n' {
            self.pos.line += 1;
            self.pos.col = 1;
        } else {
            self.pos.col += 1;
        }
        Some(c)
    }

    fn bump_while(&mut self, keep: impl Fn(char) -> bool) {
        while self.peek(0).is_some_and(&keep) {
            self.bump();
        }
    }

    /// Skips a nested block comment whose `/*` is next; stops at the end of the text.
    fn skip_block_comment(&mut self) {
        self.bump();
        self.bump();
        let mut depth = 1usize;
        while depth > 0 {
            match (self.peek(0), self.peek(1)) {
                (None, _) => return,
                (Some('/'), Some('*')) => {
                    self.bump();
                    self.bump();
                    depth += 1;
                }
                (Some('*'), Some('/')) => {
                    self.bump();
                    self.bump();
                    depth -= 1;
                }
                _ => {
                    self.bump();
                }
            }
        }
    }

    /// Skips a quoted string or char whose opening `quote` is next, honouring `\` escapes.
    fn skip_quoted(&mut self, quote: char) {
        self.bump();
        while let Some(c) = self.bump() {
            if c == '\\' {
                self.bump();
            } else if c == quote {
                return;
            }
        }
    }

    /// Skips a raw string whose `#`s and `"` come next (the `r` is already consumed).
    fn skip_raw_string(&mut self) {
        let mut hashes = 0usize;
        while self.peek(0) == Some('#') {
            self.bump();
            hashes += 1;
        }
        self.bump(); // the opening quote
        while let Some(c) = self.bump() {
            if c == '"' && (0..hashes).all(|k| self.peek(k) == Some('#')) {
                for _ in 0..hashes {
                    self.bump();
                }
                return;
            }
        }
    }

    /// Whether `#`* then `"` start at `n` chars ahead: a raw string's opening.
    fn raw_string_opens_at(&mut self, n: usize) -> bool {
        let mut k = n;
        while self.peek(k) == Some('#') {
            k += 1;
        }
        self.peek(k) == Some('"')
    }
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

fn lex(text: &str) -> Vec<Token> {
    let mut cur = Cursor::new(text);
    let mut tokens = Vec::new();
    while let Some(c) = cur.peek(0) {
        let at = cur.pos;
        let kind = match c {
            _ if c.is_whitespace() => {
                cur.bump();
                continue;
            }
            '/' if cur.peek(1) == Some('/') => {
                cur.bump_while(|c| c != '\n');
                continue;
            }
            '/' if cur.peek(1) == Some('*') => {
                cur.skip_block_comment();
                continue;
            }
            '(' | '[' | '{' => {
                cur.bump();
                Kind::Open(c)
            }
            ')' | ']' | '}' => {
                cur.bump();
                Kind::Close
            }
            ':' => {
                cur.bump();
                Kind::Colon
            }
            ',' => {
                cur.bump();
                Kind::Comma
            }
            '"' | '\'' => {
                cur.skip_quoted(c);
                Kind::Atom
            }
            'b' if matches!(cur.peek(1), Some('"' | '\'')) => {
                cur.bump();
                let quote = cur.peek(0).unwrap_or('"');
                cur.skip_quoted(quote);
                Kind::Atom
            }
            'b' if cur.peek(1) == Some('r') && cur.raw_string_opens_at(2) => {
                cur.bump();
                cur.bump();
                cur.skip_raw_string();
                Kind::Atom
            }
            'r' if cur.raw_string_opens_at(1) => {
                cur.bump();
                cur.skip_raw_string();
                Kind::Atom
            }
            'r' if cur.peek(1) == Some('#') => {
                // A raw identifier, r#name.
                cur.bump();
                cur.bump();
                let mut name = String::new();
                while let Some(c) = cur.peek(0).filter(|&c| is_ident_char(c)) {
                    name.push(c);
                    cur.bump();
                }
                Kind::Ident(name)
            }
            _ if c.is_alphabetic() || c == '_' => {
                let mut name = String::new();
                while let Some(c) = cur.peek(0).filter(|&c| is_ident_char(c)) {
                    name.push(c);
                    cur.bump();
                }
                Kind::Ident(name)
            }
            _ if c.is_ascii_digit() || matches!(c, '+' | '-' | '.') => {
                cur.bump();
                cur.bump_while(|c| is_ident_char(c) || matches!(c, '+' | '-' | '.'));
                Kind::Atom
            }
            _ => {
                cur.bump();
                Kind::Atom
            }
        };
        tokens.push(Token { kind, at });
    }
    tokens
}

/// Nesting deeper than this is scanned without recording (and without recursing further), so
/// that no text can exhaust the stack. ron itself refuses nesting beyond 128.
const MAX_DEPTH: usize = 200;

struct Scanner<'t> {
    tokens: &'t [Token],
    next: usize,
    found: ValuePositions,
}

impl Scanner<'_> {
    fn peek(&self, n: usize) -> Option<&Kind> {
        self.tokens.get(self.next + n).map(|t| &t.kind)
    }

    /// Scans one value at `path`. Consumes at least one token unless the text has ended or the
    /// next token closes a bracket (which is left to the caller).
    fn value(&mut self, path: String, depth: usize) {
        let Some(token) = self.tokens.get(self.next) else {
            return;
        };
        if depth > MAX_DEPTH {
            self.skip_balanced();
            return;
        }
        match &token.kind {
            Kind::Close => {}
            Kind::Ident(name) => {
                self.found.record(&path, token.at);
                let transparent = name == "Some";
                self.next += 1;
                if self.peek(0) == Some(&Kind::Open('(')) {
                    self.next += 1;
                    self.contents(&path, transparent, depth + 1);
                }
            }
            Kind::Open(bracket) => {
                self.found.record(&path, token.at);
                let bracket = *bracket;
                self.next += 1;
                if bracket == '{' {
                    self.skip_until_close();
                } else {
                    self.contents(&path, false, depth + 1);
                }
            }
            Kind::Colon | Kind::Comma | Kind::Atom => {
                self.found.record(&path, token.at);
                self.next += 1;
            }
        }
    }

    /// Scans the contents of a bracket whose opening is consumed, through its closing.
    /// `name: value` pairs are struct fields; anything else is a list or tuple element.
    fn contents(&mut self, path: &str, transparent: bool, depth: usize) {
        let mut index = 0usize;
        loop {
            match self.peek(0) {
                None => return,
                Some(Kind::Close) => {
                    self.next += 1;
                    return;
                }
                Some(Kind::Comma) => {
                    self.next += 1;
                    index += 1;
                }
                Some(Kind::Ident(name)) if self.peek(1) == Some(&Kind::Colon) => {
                    let child = if path.is_empty() {
                        name.clone()
                    } else {
                        format!("{path}.{name}")
                    };
                    self.next += 2;
                    self.value(child, depth);
                }
                Some(_) => {
                    let child = if transparent && index == 0 {
                        path.to_owned()
                    } else {
                        format!("{path}[{index}]")
                    };
                    self.value(child, depth);
                }
            }
        }
    }

    /// Skips tokens through the closing bracket of a group whose opening is consumed.
    fn skip_until_close(&mut self) {
        let mut depth = 1usize;
        while let Some(kind) = self.peek(0) {
            match kind {
                Kind::Open(_) => depth += 1,
                Kind::Close => depth -= 1,
                _ => {}
            }
            self.next += 1;
            if depth == 0 {
                return;
            }
        }
    }

    /// Skips one token, and if it opens a bracket, everything through its closing.
    fn skip_balanced(&mut self) {
        match self.peek(0) {
            None | Some(Kind::Close) => {}
            Some(Kind::Open(_)) => {
                self.next += 1;
                self.skip_until_close();
            }
            Some(_) => self.next += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TEXT: &str = r##"// header
Scene(
    format: 1, /* a /* nested */ comment ) ] */
    name: "a \" tricky ) string",
    notes: Some(r#"raw " ) string"#),
    branches: [
        Branch(
            centerline: [(0.0, 0.0, 0.0), (0, -1e3, +2.5)],
        ),
        Branch(parent: Some(0), sections: [Section(tangent: (0.0, 0.0, 1.0))]),
    ],
    camera: Some(CameraStart(position: (1.0, 2.0, 3.0))),
    map: {"k": (1, 2)},
    after: 'c',
)
"##;

    fn at(line: usize, col: usize) -> Option<Position> {
        Some(Position { line, col })
    }

    #[test]
    fn records_values_by_path() {
        let found = ValuePositions::scan(TEXT);
        assert_eq!(found.get(""), at(2, 1));
        assert_eq!(found.get("format"), at(3, 13));
        assert_eq!(found.get("name"), at(4, 11));
        assert_eq!(found.get("notes"), at(5, 12));
        assert_eq!(found.get("branches"), at(6, 15));
        assert_eq!(found.get("branches[0]"), at(7, 9));
        assert_eq!(found.get("branches[0].centerline[1]"), at(8, 43));
        assert_eq!(found.get("branches[0].centerline[1][1]"), at(8, 47));
        assert_eq!(found.get("branches[1].parent"), at(10, 24));
        assert_eq!(found.get("branches[1].sections[0].tangent"), at(10, 61));
        assert_eq!(found.get("camera.position"), at(12, 40));
        assert_eq!(found.get("after"), at(14, 12));
    }

    #[test]
    fn falls_back_to_enclosing_value() {
        let found = ValuePositions::scan(TEXT);
        assert_eq!(
            found.locate("branches[1].sections[0].polygon[3]"),
            Position { line: 10, col: 44 }
        );
        assert_eq!(found.locate("nothing.here"), Position { line: 2, col: 1 });
        assert_eq!(ValuePositions::scan("").locate("a[0]"), Position::START);
    }

    #[test]
    fn survives_unterminated_and_unbalanced_text() {
        for text in [
            "Scene(",
            "\"unterminated",
            "r#\"raw",
            "/* open",
            "b'",
            ")))]]]",
            "(((",
            "r#",
            "a: b: c:",
            "Some(",
            "br##\"x\"#",
            "{{{(",
            "\u{feff}é(ß: 1)",
        ] {
            let _ = ValuePositions::scan(text).locate("x.y[1]");
        }
        let deep = "(".repeat(100_000) + &")".repeat(3);
        let _ = ValuePositions::scan(&deep);
        let deep = "Some(".repeat(100_000);
        let _ = ValuePositions::scan(&deep);
        let deep = "a: [".repeat(100_000);
        let _ = ValuePositions::scan(&deep);
    }

    proptest! {
        #[test]
        fn never_panics(text in "\\PC{0,200}") {
            let _ = ValuePositions::scan(&text).locate("branches[0].sections[0].s");
        }

        #[test]
        fn never_panics_on_ron_like_text(
            text in "[()\\[\\]{}:,\"'#/*rb\\\\a-z0-9 \n.-]{0,300}"
        ) {
            let _ = ValuePositions::scan(&text).locate("a.b[0]");
        }
    }
}
