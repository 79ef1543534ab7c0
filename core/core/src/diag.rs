//! Diagnostics that name the file, line and column: `FILE:LINE:COL: message`.
//!
//! serde_yaml reports positions for syntax and type errors only; semantic checks (a negative
//! stiffness, an unknown primitive) need the position of a field after deserialisation. A
//! [`SourceMap`] records, for every key path of a YAML file (`root.sequence[1].action.params`),
//! where it was written, from yaml-rust2's marked event stream.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser};
use yaml_rust2::scanner::Marker;

/// One error at one place.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// The file.
    pub file: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub col: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.file.display(), self.line, self.col, self.message)
    }
}

/// Every problem found in a set of files; validation collects them all before failing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// No problems.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Adds one.
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }

    /// Adds many.
    pub fn extend(&mut self, other: Diagnostics) {
        self.0.extend(other.0);
    }

    /// Ok when empty.
    pub fn into_result(self) -> Result<(), Diagnostics> {
        if self.is_empty() { Ok(()) } else { Err(self) }
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

impl From<Diagnostic> for Diagnostics {
    fn from(d: Diagnostic) -> Self {
        Self(vec![d])
    }
}

/// Where each key path of one YAML file was written.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    file: PathBuf,
    spans: HashMap<String, (usize, usize)>,
}

impl SourceMap {
    /// Maps `text`, the contents of `file`. A syntax error leaves the map partial; serde_yaml then
    /// reports the error itself.
    pub fn new(file: &Path, text: &str) -> Self {
        let mut rec = Recorder { stack: Vec::new(), spans: HashMap::new() };
        let _ = Parser::new_from_str(text).load(&mut rec, false);
        Self { file: file.to_path_buf(), spans: rec.spans }
    }

    /// The file this map belongs to.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Position of `path`, or of its nearest recorded ancestor, or 1:1.
    pub fn position(&self, path: &str) -> (usize, usize) {
        let mut p = path;
        loop {
            if let Some(pos) = self.spans.get(p) {
                return *pos;
            }
            match p.rfind(['.', '[']) {
                Some(i) => p = &p[..i],
                None => return self.spans.get("").copied().unwrap_or((1, 1)),
            }
        }
    }

    /// Whether the file holds the key `path` itself (not only an ancestor).
    pub fn has(&self, path: &str) -> bool {
        self.spans.contains_key(path)
    }

    /// A diagnostic at `path`.
    pub fn error(&self, path: &str, message: impl Into<String>) -> Diagnostic {
        let (line, col) = self.position(path);
        Diagnostic { file: self.file.clone(), line, col, message: message.into() }
    }
}

/// A diagnostic for a whole file (cannot be read, and so on): line 1, column 1.
pub fn file_error(file: &Path, message: impl Into<String>) -> Diagnostic {
    Diagnostic { file: file.to_path_buf(), line: 1, col: 1, message: message.into() }
}

/// Turns a serde_yaml error into a diagnostic, keeping its position.
pub fn yaml_error(file: &Path, err: &serde_yaml::Error) -> Diagnostic {
    let (line, col) = err.location().map(|l| (l.line(), l.column())).unwrap_or((1, 1));
    // serde_yaml appends " at line L column C"; the prefix already says so.
    let mut msg = err.to_string();
    if let Some(i) = msg.find(" at line ") {
        msg.truncate(i);
    }
    Diagnostic { file: file.to_path_buf(), line, col, message: redact_contents(&msg) }
}

/// Longest quoted value an error message may repeat [characters].
const MAX_QUOTED_CHARS: usize = 32;

/// Drops long quoted values from a parser's message. serde_yaml quotes the offending value
/// (`invalid type: string "..."`); for a file that is not YAML at all (a `subtree:` naming some
/// other file) that value is the whole file, which an error must not print. Values of up to
/// 32 characters, the usual mistyped field or number, are kept.
pub fn redact_contents(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len().min(256));
    let mut rest = msg;
    while let Some(start) = rest.find(['"', '`']) {
        let quote = rest.as_bytes()[start] as char;
        out.push_str(&rest[..start]);
        let body = &rest[start + 1..];
        // The closing quote, skipping backslash escapes.
        let mut end = None;
        let mut escaped = false;
        for (i, c) in body.char_indices() {
            match c {
                '\\' if !escaped => escaped = true,
                c if c == quote && !escaped => {
                    end = Some(i);
                    break;
                }
                _ => escaped = false,
            }
        }
        let Some(end) = end else {
            // Unbalanced: keep what is short, drop the rest.
            let n = body.chars().count();
            if n > MAX_QUOTED_CHARS {
                out.push_str(&format!("(a value of {n} characters)"));
            } else {
                out.push(quote);
                out.push_str(body);
            }
            return out;
        };
        let value = &body[..end];
        let n = value.chars().count();
        if n > MAX_QUOTED_CHARS {
            out.push_str(&format!("(a value of {n} characters, not shown)"));
        } else {
            out.push(quote);
            out.push_str(value);
            out.push(quote);
        }
        rest = &body[end + 1..];
    }
    out.push_str(rest);
    out
}

enum Frame {
    Map { path: String, key: Option<String> },
    Seq { path: String, index: usize },
}

struct Recorder {
    stack: Vec<Frame>,
    spans: HashMap<String, (usize, usize)>,
}

fn join(parent: &str, key: &str) -> String {
    if parent.is_empty() { key.to_string() } else { format!("{parent}.{key}") }
}

impl Recorder {
    /// The path of the value that starts now, recording its position; `None` when a map key.
    fn next_value_path(&mut self, mark: Marker, scalar: Option<&str>) -> Option<String> {
        let pos = (mark.line(), mark.col() + 1);
        match self.stack.last_mut() {
            None => {
                self.spans.insert(String::new(), pos);
                Some(String::new())
            }
            Some(Frame::Map { path, key }) => match key.take() {
                None => {
                    let k = scalar.unwrap_or("?").to_string();
                    let p = join(path, &k);
                    self.spans.entry(p).or_insert(pos);
                    *key = Some(k);
                    None
                }
                Some(k) => Some(join(path, &k)),
            },
            Some(Frame::Seq { path, index }) => {
                let p = format!("{path}[{index}]");
                *index += 1;
                self.spans.entry(p.clone()).or_insert(pos);
                Some(p)
            }
        }
    }
}

impl MarkedEventReceiver for Recorder {
    fn on_event(&mut self, ev: Event, mark: Marker) {
        match ev {
            Event::Scalar(s, ..) => {
                let _ = self.next_value_path(mark, Some(&s));
            }
            Event::Alias(_) => {
                let _ = self.next_value_path(mark, Some("*"));
            }
            Event::MappingStart(..) => {
                if let Some(path) = self.next_value_path(mark, None) {
                    self.stack.push(Frame::Map { path, key: None });
                } else {
                    // A mapping used as a key: track it under a placeholder.
                    self.stack.push(Frame::Map { path: "?".into(), key: None });
                }
            }
            Event::SequenceStart(..) => {
                let path = self.next_value_path(mark, None).unwrap_or_else(|| "?".into());
                self.stack.push(Frame::Seq { path, index: 0 });
            }
            Event::MappingEnd | Event::SequenceEnd => {
                self.stack.pop();
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_map_to_lines_and_columns() {
        let text = "a: 1\nb:\n  c: [1, 2]\n  d:\n    - e: x\n    - f: y\n";
        let m = SourceMap::new(Path::new("t.yaml"), text);
        assert_eq!(m.position("a"), (1, 1));
        assert_eq!(m.position("b.c"), (3, 3));
        assert_eq!(m.position("b.d[1].f"), (6, 7));
        assert_eq!(m.position("b.d[1].f.missing"), (6, 7));
        assert_eq!(m.error("b.c", "bad").to_string(), "t.yaml:3:3: bad");
    }

    #[test]
    fn serde_errors_keep_their_position() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct S {
            a: f64,
        }
        let err = serde_yaml::from_str::<S>("a: 1\nzz: 2\n").err();
        let d = err.map(|e| yaml_error(Path::new("f.yaml"), &e));
        let d = d.map(|d| (d.line, d.col));
        assert_eq!(d, Some((2, 1)));
    }

    #[test]
    fn long_quoted_values_are_not_repeated() {
        let secret = "root:x:0:0:root:/root:/bin/bash daemon:x:1:1:daemon:/usr/sbin";
        let err = serde_yaml::from_str::<std::collections::BTreeMap<String, f64>>(secret).err();
        let d = err.map(|e| yaml_error(Path::new("f.yaml"), &e).message).unwrap_or_default();
        assert!(!d.contains("root:x"), "{d}");
        assert!(d.contains("(a value of 61 characters, not shown)"), "{d}");
        assert_eq!(
            redact_contents("invalid type: string \"abc\", expected f64"),
            "invalid type: string \"abc\", expected f64"
        );
        assert_eq!(redact_contents("unknown field `zz`, expected `a`"), "unknown field `zz`, expected `a`");
    }
}
