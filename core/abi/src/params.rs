//! A reader for the parameters the host passes to a plugin's `create`: one flat JSON object whose
//! values are numbers, lists of numbers, strings, booleans or `null` (the host writes a
//! non-finite number as `null`). Nested objects are refused. It exists so that a plugin needs
//! nothing but this crate; a plugin that prefers serde_json may parse the same text with it.
//!
//! ```
//! use tacdiff_abi::params::Params;
//!
//! let p = Params::parse(r#"{"time_constant_s": 0.01, "axes": [1, 1, 0], "verbose": true}"#)?;
//! p.only(&["time_constant_s", "axes", "verbose"])?;
//! assert_eq!(p.number("time_constant_s", 0.005)?, 0.01);
//! assert_eq!(p.numbers("axes", [0.0; 3])?, [1.0, 1.0, 0.0]);
//! assert!(p.flag("verbose", false)?);
//! assert_eq!(p.text("mode", "plain")?, "plain"); // absent: the default
//! # Ok::<(), tacdiff_abi::params::ParamError>(())
//! ```

use std::fmt;

/// One parameter value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A JSON number.
    Number(f64),
    /// A JSON array of numbers.
    Numbers(Vec<f64>),
    /// A JSON string.
    Text(String),
    /// `true` or `false`.
    Flag(bool),
    /// `null` (the host's way of writing NaN or an infinity).
    Null,
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Number(_) => "a number",
            Value::Numbers(_) => "a list of numbers",
            Value::Text(_) => "a string",
            Value::Flag(_) => "a boolean",
            Value::Null => "null (not a finite number)",
        }
    }
}

/// Why the parameters were refused: the text is malformed (`key` is `None`, the message gives the
/// byte offset) or one parameter is wrong (`key` names it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter at fault, if the text itself is well-formed.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl ParamError {
    /// An error about parameter `key` (for a plugin's own checks, e.g. a range).
    pub fn for_key(key: &str, message: impl Into<String>) -> Self {
        Self { key: Some(key.to_string()), message: message.into() }
    }

    fn syntax(at: usize, message: impl fmt::Display) -> Self {
        Self { key: None, message: format!("{message} at byte {at}") }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(k) => write!(f, "parameter `{k}`: {}", self.message),
            None => write!(f, "parameters are not a flat JSON object: {}", self.message),
        }
    }
}

impl std::error::Error for ParamError {}

/// So that `?` works inside `ExportFilter::create` / `ExportPolicy::create`.
impl From<ParamError> for String {
    fn from(e: ParamError) -> Self {
        e.to_string()
    }
}

/// The parsed parameters, in the order given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    entries: Vec<(String, Value)>,
}

impl Params {
    /// Parses the host's JSON object. Duplicate keys and nested objects are errors.
    pub fn parse(json: &str) -> Result<Self, ParamError> {
        let mut r = Reader { s: json.as_bytes(), at: 0 };
        let mut entries: Vec<(String, Value)> = Vec::new();
        r.expect(b'{')?;
        if !r.eat(b'}') {
            loop {
                let key_at = r.skip_ws();
                let key = r.string()?;
                if entries.iter().any(|(k, _)| *k == key) {
                    return Err(ParamError::syntax(key_at, format_args!("duplicate key `{key}`")));
                }
                r.expect(b':')?;
                let value = r.value(&key)?;
                entries.push((key, value));
                if r.eat(b'}') {
                    break;
                }
                r.expect(b',')?;
            }
        }
        let end = r.skip_ws();
        if end != r.s.len() {
            return Err(ParamError::syntax(end, "text after the object"));
        }
        Ok(Self { entries })
    }

    /// The raw value of `key`, if given.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// The keys given, in order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    /// Refuses any key not in `known` (a misspelt parameter would otherwise be ignored silently).
    pub fn only(&self, known: &[&str]) -> Result<(), ParamError> {
        match self.keys().find(|k| !known.contains(k)) {
            Some(k) => {
                Err(ParamError::for_key(k, format!("unknown; this plugin reads {}", known.join(", "))))
            }
            None => Ok(()),
        }
    }

    /// Number `key`, or `default` when absent. `null` (a non-finite number) is an error.
    pub fn number(&self, key: &str, default: f64) -> Result<f64, ParamError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Number(x)) => Ok(*x),
            Some(v) => Err(wrong(key, "a number", v)),
        }
    }

    /// List of exactly `N` numbers `key`, or `default` when absent.
    pub fn numbers<const N: usize>(&self, key: &str, default: [f64; N]) -> Result<[f64; N], ParamError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Numbers(v)) => <[f64; N]>::try_from(v.as_slice())
                .map_err(|_| ParamError::for_key(key, format!("expected {N} numbers, got {}", v.len()))),
            Some(v) => Err(wrong(key, "a list of numbers", v)),
        }
    }

    /// String `key`, or `default` when absent.
    pub fn text(&self, key: &str, default: &str) -> Result<String, ParamError> {
        match self.get(key) {
            None => Ok(default.to_string()),
            Some(Value::Text(s)) => Ok(s.clone()),
            Some(v) => Err(wrong(key, "a string", v)),
        }
    }

    /// Boolean `key`, or `default` when absent.
    pub fn flag(&self, key: &str, default: bool) -> Result<bool, ParamError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Flag(b)) => Ok(*b),
            Some(v) => Err(wrong(key, "a boolean", v)),
        }
    }
}

fn wrong(key: &str, wanted: &str, got: &Value) -> ParamError {
    ParamError::for_key(key, format!("expected {wanted}, got {}", got.kind()))
}

/// A cursor over the JSON text (bytes; strings are re-checked as UTF-8 by construction, since the
/// input is a `&str` and the reader splits only at ASCII bytes).
struct Reader<'a> {
    s: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn skip_ws(&mut self) -> usize {
        while self.s.get(self.at).is_some_and(|b| matches!(b, b' ' | b'\t' | b'\n' | b'\r')) {
            self.at += 1;
        }
        self.at
    }

    fn eat(&mut self, b: u8) -> bool {
        self.skip_ws();
        if self.s.get(self.at) == Some(&b) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, b: u8) -> Result<(), ParamError> {
        if self.eat(b) { Ok(()) } else { Err(self.unexpected(&format!("`{}`", b as char))) }
    }

    fn unexpected(&self, wanted: &str) -> ParamError {
        match self.s.get(self.at) {
            None => ParamError::syntax(self.at, format_args!("expected {wanted}, found the end")),
            Some(&b) if b.is_ascii_graphic() => {
                ParamError::syntax(self.at, format_args!("expected {wanted}, found `{}`", b as char))
            }
            Some(_) => ParamError::syntax(self.at, format_args!("expected {wanted}")),
        }
    }

    fn value(&mut self, key: &str) -> Result<Value, ParamError> {
        self.skip_ws();
        match self.s.get(self.at) {
            Some(b'"') => Ok(Value::Text(self.string()?)),
            Some(b'[') => {
                self.at += 1;
                let mut v = Vec::new();
                if !self.eat(b']') {
                    loop {
                        self.skip_ws();
                        if !self.s.get(self.at).is_some_and(|b| *b == b'-' || b.is_ascii_digit()) {
                            return Err(ParamError::for_key(
                                key,
                                format!("a list may hold only numbers (byte {})", self.at),
                            ));
                        }
                        v.push(self.number()?);
                        if self.eat(b']') {
                            break;
                        }
                        self.expect(b',')?;
                    }
                }
                Ok(Value::Numbers(v))
            }
            Some(b'{') => Err(ParamError::for_key(key, "nested objects are not supported")),
            Some(b't') => self.word("true", Value::Flag(true)),
            Some(b'f') => self.word("false", Value::Flag(false)),
            Some(b'n') => self.word("null", Value::Null),
            Some(b) if *b == b'-' || b.is_ascii_digit() => Ok(Value::Number(self.number()?)),
            _ => Err(self.unexpected("a value")),
        }
    }

    fn word(&mut self, w: &str, v: Value) -> Result<Value, ParamError> {
        if self.s[self.at..].starts_with(w.as_bytes()) {
            self.at += w.len();
            Ok(v)
        } else {
            Err(self.unexpected("a value"))
        }
    }

    /// A number in JSON's grammar: `-? (0 | [1-9][0-9]*) (. [0-9]+)? ([eE] [+-]? [0-9]+)?`.
    fn number(&mut self) -> Result<f64, ParamError> {
        let start = self.at;
        let digits = |r: &mut Self| {
            let from = r.at;
            while r.s.get(r.at).is_some_and(u8::is_ascii_digit) {
                r.at += 1;
            }
            r.at - from
        };
        if self.s.get(self.at) == Some(&b'-') {
            self.at += 1;
        }
        let int_at = self.at;
        let n = digits(self);
        if n == 0 || (n > 1 && self.s[int_at] == b'0') {
            return Err(ParamError::syntax(start, "malformed number"));
        }
        if self.s.get(self.at) == Some(&b'.') {
            self.at += 1;
            if digits(self) == 0 {
                return Err(ParamError::syntax(start, "malformed number"));
            }
        }
        if self.s.get(self.at).is_some_and(|b| *b == b'e' || *b == b'E') {
            self.at += 1;
            if self.s.get(self.at).is_some_and(|b| *b == b'+' || *b == b'-') {
                self.at += 1;
            }
            if digits(self) == 0 {
                return Err(ParamError::syntax(start, "malformed number"));
            }
        }
        // The slice is ASCII digits, signs, `.` and `e` only, so it is valid UTF-8.
        let text = std::str::from_utf8(&self.s[start..self.at])
            .map_err(|_| ParamError::syntax(start, "malformed number"))?;
        text.parse::<f64>().map_err(|_| ParamError::syntax(start, "malformed number"))
    }

    fn string(&mut self) -> Result<String, ParamError> {
        self.skip_ws();
        if self.s.get(self.at) != Some(&b'"') {
            return Err(self.unexpected("a string"));
        }
        let start = self.at;
        self.at += 1;
        let mut out: Vec<u8> = Vec::new();
        loop {
            match self.s.get(self.at) {
                None => return Err(ParamError::syntax(start, "unterminated string")),
                Some(b'"') => {
                    self.at += 1;
                    break;
                }
                Some(b'\\') => {
                    let esc_at = self.at;
                    self.at += 1;
                    let c = match self.s.get(self.at) {
                        Some(b'"') => '"',
                        Some(b'\\') => '\\',
                        Some(b'/') => '/',
                        Some(b'b') => '\u{8}',
                        Some(b'f') => '\u{c}',
                        Some(b'n') => '\n',
                        Some(b'r') => '\r',
                        Some(b't') => '\t',
                        Some(b'u') => self.unicode_escape(esc_at)?,
                        _ => return Err(ParamError::syntax(esc_at, "unknown escape")),
                    };
                    self.at += 1;
                    let mut buf = [0u8; 4];
                    out.extend_from_slice(c.encode_utf8(&mut buf).as_bytes());
                }
                Some(b) if *b < 0x20 => {
                    return Err(ParamError::syntax(self.at, "control character in a string"));
                }
                Some(b) => {
                    out.push(*b);
                    self.at += 1;
                }
            }
        }
        // Only whole UTF-8 sequences of the input and encoded chars were copied.
        String::from_utf8(out).map_err(|_| ParamError::syntax(start, "string is not UTF-8"))
    }

    /// `\uXXXX`, with a surrogate pair as two escapes. Leaves `at` on the last hex digit.
    fn unicode_escape(&mut self, esc_at: usize) -> Result<char, ParamError> {
        let hex4 = |r: &Self, from: usize| -> Option<u32> {
            let h = r.s.get(from..from + 4)?;
            u32::from_str_radix(std::str::from_utf8(h).ok()?, 16).ok()
        };
        let bad = || ParamError::syntax(esc_at, "malformed \\u escape");
        let hi = hex4(self, self.at + 1).ok_or_else(bad)?;
        self.at += 4;
        let code = if (0xD800..0xDC00).contains(&hi) {
            if self.s.get(self.at + 1..self.at + 3) != Some(b"\\u") {
                return Err(bad());
            }
            let lo = hex4(self, self.at + 3).ok_or_else(bad)?;
            if !(0xDC00..0xE000).contains(&lo) {
                return Err(bad());
            }
            self.at += 6;
            0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00)
        } else {
            hi
        };
        char::from_u32(code).ok_or_else(bad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_every_value_type_and_falls_back_to_defaults() -> Result<(), ParamError> {
        let p = Params::parse(
            " {\"a\": -1.5e-3, \"v\": [1, 2.5, -3E2], \"s\": \"x\\\"y\\u00e9\\ud83d\\ude00\", \"b\": false, \"n\": null, \"e\": []}\n",
        )?;
        assert_eq!(p.number("a", 0.0)?, -1.5e-3);
        assert_eq!(p.numbers("v", [0.0; 3])?, [1.0, 2.5, -300.0]);
        assert_eq!(p.text("s", "")?, "x\"y\u{e9}\u{1F600}");
        assert!(!p.flag("b", true)?);
        assert_eq!(p.get("n"), Some(&Value::Null));
        assert_eq!(p.numbers::<0>("e", [])?, []);
        assert_eq!(p.number("absent", 7.0)?, 7.0);
        assert_eq!(p.keys().collect::<Vec<_>>(), ["a", "v", "s", "b", "n", "e"]);
        assert_eq!(Params::parse("{}")?, Params::default());
        Ok(())
    }

    #[test]
    fn a_wrong_type_names_the_key_and_both_types() {
        let p = Params::parse(r#"{"gain": "high", "axes": [1, 2], "tau": null}"#).expect("parses");
        let e = p.number("gain", 1.0).expect_err("a string");
        assert_eq!(e.to_string(), "parameter `gain`: expected a number, got a string");
        let e = p.numbers("axes", [0.0; 3]).expect_err("two numbers");
        assert_eq!(e.to_string(), "parameter `axes`: expected 3 numbers, got 2");
        let e = p.number("tau", 1.0).expect_err("null");
        assert_eq!(e.key.as_deref(), Some("tau"));
        let e = p.only(&["gain", "axes"]).expect_err("tau is unknown");
        assert_eq!(e.to_string(), "parameter `tau`: unknown; this plugin reads gain, axes");
        assert!(p.only(&["axes", "tau", "gain"]).is_ok());
    }

    #[test]
    fn malformed_text_is_refused_with_its_place() {
        for (text, expected) in [
            ("", "expected `{`, found the end at byte 0"),
            ("[1]", "expected `{`, found `[` at byte 0"),
            (r#"{"a": 1,}"#, "expected a string, found `}` at byte 8"),
            (r#"{"a": 1 "b": 2}"#, "expected `,`, found `\"` at byte 8"),
            (r#"{"a": 01}"#, "malformed number at byte 6"),
            (r#"{"a": 1.}"#, "malformed number at byte 6"),
            (r#"{"a": tru}"#, "expected a value, found `t` at byte 6"),
            (r#"{"a": "x}"#, "unterminated string at byte 6"),
            (r#"{"a": 1, "a": 2}"#, "duplicate key `a` at byte 9"),
            (r#"{"a": 1} x"#, "text after the object at byte 9"),
            (r#"{"a": "\q"}"#, "unknown escape at byte 7"),
            (r#"{"a": "\ud800"}"#, "malformed \\u escape at byte 7"),
        ] {
            let e = Params::parse(text).expect_err(text);
            assert_eq!(e.key, None, "{text}");
            assert_eq!(e.message, expected, "{text}");
        }
        let e = Params::parse(r#"{"k": {"x": 1}}"#).expect_err("nested");
        assert_eq!(e.to_string(), "parameter `k`: nested objects are not supported");
        let e = Params::parse(r#"{"k": [1, "x"]}"#).expect_err("mixed list");
        assert_eq!(e.key.as_deref(), Some("k"));
    }

    #[test]
    fn non_ascii_text_survives() -> Result<(), ParamError> {
        let p = Params::parse("{\"name\": \"Kraft 5 N · µ\"}")?;
        assert_eq!(p.text("name", "")?, "Kraft 5 N · µ");
        Ok(())
    }
}
