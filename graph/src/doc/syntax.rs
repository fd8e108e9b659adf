//! A small RON reader that keeps the source span of every value.
//!
//! The `ron` crate deserializes straight into types and forgets where each value
//! came from. Validation needs `file:line:col` for a param or a port deep inside a
//! document, so documents are first read into this spanned tree. The grammar is
//! RON's: named/unnamed structs and tuples, maps, lists, strings (plain and raw),
//! chars, numbers (incl. hex, `inf`, `NaN`), booleans, identifiers, `//` and
//! nested `/* */` comments, and `#![enable(..)]` attributes (skipped).

use super::source::Span;

/// A value read from RON, with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct SValue {
    pub kind: SKind,
    pub span: Span,
}

/// The kinds of RON value.
#[derive(Debug, Clone, PartialEq)]
pub enum SKind {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Char(char),
    /// A bare identifier: a unit struct or unit enum variant (e.g. `None`, `Reflect`).
    Ident(String),
    List(Vec<SValue>),
    Map(Vec<(SValue, SValue)>),
    /// `Name(a, b)` or `(a, b)`.
    Tuple(Option<String>, Vec<SValue>),
    /// `Name(key: value, ..)` or `(key: value, ..)`.
    Struct(Option<String>, Vec<(SKey, SValue)>),
}

/// A struct field name with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct SKey {
    pub name: String,
    pub span: Span,
}

/// A syntax error at a byte offset.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    pub span: Span,
    pub message: String,
}

/// The fields of a struct value, in document order.
pub type Fields = [(SKey, SValue)];

impl SValue {
    /// A short name of the value's kind, for error messages.
    pub fn kind_name(&self) -> &'static str {
        match &self.kind {
            SKind::Bool(_) => "a bool",
            SKind::Int(_) => "an integer",
            SKind::Float(_) => "a float",
            SKind::Str(_) => "a string",
            SKind::Char(_) => "a char",
            SKind::Ident(_) => "an identifier",
            SKind::List(_) => "a list",
            SKind::Map(_) => "a map",
            SKind::Tuple(..) => "a tuple",
            SKind::Struct(..) => "a struct",
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match &self.kind {
            SKind::Str(s) => Some(s),
            _ => None,
        }
    }

    /// Struct fields, treating an empty tuple `()` as an empty struct.
    pub fn as_struct(&self) -> Option<(Option<&str>, &Fields)> {
        match &self.kind {
            SKind::Struct(n, f) => Some((n.as_deref(), f)),
            SKind::Tuple(n, v) if v.is_empty() => Some((n.as_deref(), &[])),
            _ => None,
        }
    }
}

/// Parse a whole RON document held in `text` (file id `file`).
pub fn parse(text: &str, file: u32) -> Result<SValue, SyntaxError> {
    let mut p = Parser {
        s: text.as_bytes(),
        text,
        pos: 0,
        file,
        depth: 0,
    };
    p.skip_ws()?;
    p.skip_attributes()?;
    let v = p.value()?;
    p.skip_ws()?;
    if p.pos < p.s.len() {
        return Err(p.err_here("unexpected text after the end of the document"));
    }
    Ok(v)
}

/// Deepest nesting accepted; deeper input is an error, never a stack overflow.
const MAX_DEPTH: usize = 128;

struct Parser<'a> {
    s: &'a [u8],
    text: &'a str,
    pos: usize,
    file: u32,
    depth: usize,
}

impl<'a> Parser<'a> {
    fn span(&self, start: usize) -> Span {
        Span {
            file: self.file,
            start,
            end: self.pos.max(start),
        }
    }

    fn err_at(&self, start: usize, msg: impl Into<String>) -> SyntaxError {
        SyntaxError {
            span: Span {
                file: self.file,
                start,
                end: (start + 1).min(self.s.len().max(start)),
            },
            message: msg.into(),
        }
    }

    fn err_here(&self, msg: impl Into<String>) -> SyntaxError {
        self.err_at(self.pos, msg)
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }

    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r') => self.pos += 1,
                Some(b'/') if self.s.get(self.pos + 1) == Some(&b'/') => {
                    while let Some(c) = self.peek() {
                        if c == b'\n' {
                            break;
                        }
                        self.pos += 1;
                    }
                }
                Some(b'/') if self.s.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.pos;
                    self.pos += 2;
                    let mut level = 1;
                    while level > 0 {
                        match (self.peek(), self.s.get(self.pos + 1)) {
                            (None, _) => {
                                return Err(self.err_at(start, "unterminated block comment"))
                            }
                            (Some(b'*'), Some(b'/')) => {
                                level -= 1;
                                self.pos += 2;
                            }
                            (Some(b'/'), Some(b'*')) => {
                                level += 1;
                                self.pos += 2;
                            }
                            _ => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn skip_attributes(&mut self) -> Result<(), SyntaxError> {
        while self.s[self.pos..].starts_with(b"#![") {
            let start = self.pos;
            while let Some(c) = self.peek() {
                self.pos += 1;
                if c == b']' {
                    break;
                }
            }
            if self.s.get(self.pos - 1) != Some(&b']') {
                return Err(self.err_at(start, "unterminated attribute"));
            }
            self.skip_ws()?;
        }
        Ok(())
    }

    fn expect(&mut self, c: u8) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        if self.peek() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.err_here(format!(
                "expected `{}`, found {}",
                c as char,
                self.describe_here()
            )))
        }
    }

    fn describe_here(&self) -> String {
        match self.text[self.pos..].chars().next() {
            None => "the end of the file".to_string(),
            Some(c) => format!("`{c}`"),
        }
    }

    fn value(&mut self) -> Result<SValue, SyntaxError> {
        self.skip_ws()?;
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err_here(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        let r = self.value_inner();
        self.depth -= 1;
        r
    }

    fn value_inner(&mut self) -> Result<SValue, SyntaxError> {
        let start = self.pos;
        let c = match self.peek() {
            None => return Err(self.err_here("expected a value, found the end of the file")),
            Some(c) => c,
        };
        match c {
            b'"' => {
                let s = self.string()?;
                Ok(SValue {
                    kind: SKind::Str(s),
                    span: self.span(start),
                })
            }
            b'r' if matches!(self.s.get(self.pos + 1), Some(b'"' | b'#')) => {
                let s = self.raw_string()?;
                Ok(SValue {
                    kind: SKind::Str(s),
                    span: self.span(start),
                })
            }
            b'\'' => self.char_lit(),
            b'[' => {
                self.pos += 1;
                let mut items = Vec::new();
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(b']') {
                        self.pos += 1;
                        break;
                    }
                    items.push(self.value()?);
                    self.skip_ws()?;
                    match self.peek() {
                        Some(b',') => self.pos += 1,
                        Some(b']') => {}
                        _ => {
                            return Err(self.err_here(format!(
                                "expected `,` or `]` in list, found {}",
                                self.describe_here()
                            )))
                        }
                    }
                }
                Ok(SValue {
                    kind: SKind::List(items),
                    span: self.span(start),
                })
            }
            b'{' => {
                self.pos += 1;
                let mut entries = Vec::new();
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(b'}') {
                        self.pos += 1;
                        break;
                    }
                    let k = self.value()?;
                    self.expect(b':')?;
                    let v = self.value()?;
                    entries.push((k, v));
                    self.skip_ws()?;
                    match self.peek() {
                        Some(b',') => self.pos += 1,
                        Some(b'}') => {}
                        _ => {
                            return Err(self.err_here(format!(
                                "expected `,` or `}}` in map, found {}",
                                self.describe_here()
                            )))
                        }
                    }
                }
                Ok(SValue {
                    kind: SKind::Map(entries),
                    span: self.span(start),
                })
            }
            b'(' => self.paren(None, start),
            b'0'..=b'9' | b'-' | b'+' | b'.' => self.number(),
            c if c == b'_' || c.is_ascii_alphabetic() => {
                let ident = self.ident();
                match ident.as_str() {
                    "true" => {
                        return Ok(SValue {
                            kind: SKind::Bool(true),
                            span: self.span(start),
                        })
                    }
                    "false" => {
                        return Ok(SValue {
                            kind: SKind::Bool(false),
                            span: self.span(start),
                        })
                    }
                    "inf" => {
                        return Ok(SValue {
                            kind: SKind::Float(f64::INFINITY),
                            span: self.span(start),
                        })
                    }
                    "NaN" => {
                        return Ok(SValue {
                            kind: SKind::Float(f64::NAN),
                            span: self.span(start),
                        })
                    }
                    _ => {}
                }
                let after = self.pos;
                self.skip_ws()?;
                if self.peek() == Some(b'(') {
                    self.paren(Some(ident), start)
                } else {
                    self.pos = after;
                    Ok(SValue {
                        kind: SKind::Ident(ident),
                        span: self.span(start),
                    })
                }
            }
            _ => Err(self.err_here(format!("expected a value, found {}", self.describe_here()))),
        }
    }

    /// `( ... )` after an optional name: a struct if the first item is `ident :`.
    fn paren(&mut self, name: Option<String>, start: usize) -> Result<SValue, SyntaxError> {
        self.pos += 1; // '('
        self.skip_ws()?;
        let kind = if self.peek() == Some(b')') {
            self.pos += 1;
            SKind::Tuple(name, vec![])
        } else if self.looks_like_field() {
            SKind::Struct(name, self.struct_fields()?)
        } else {
            SKind::Tuple(name, self.tuple_items()?)
        };
        Ok(SValue {
            kind,
            span: self.span(start),
        })
    }

    /// `name: value, ..)` up to and including the `)`.
    fn struct_fields(&mut self) -> Result<Vec<(SKey, SValue)>, SyntaxError> {
        let mut fields: Vec<(SKey, SValue)> = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(b')') {
                self.pos += 1;
                return Ok(fields);
            }
            let kstart = self.pos;
            if !matches!(self.peek(), Some(c) if c == b'_' || c.is_ascii_alphabetic()) {
                return Err(self.err_here(format!(
                    "expected a field name, found {}",
                    self.describe_here()
                )));
            }
            let key = self.ident();
            let kspan = self.span(kstart);
            if fields.iter().any(|(k, _)| k.name == key) {
                return Err(SyntaxError {
                    span: kspan,
                    message: format!("field `{key}` appears twice"),
                });
            }
            self.expect(b':')?;
            let v = self.value()?;
            fields.push((
                SKey {
                    name: key,
                    span: kspan,
                },
                v,
            ));
            self.comma_or_close()?;
        }
    }

    /// `value, ..)` up to and including the `)`.
    fn tuple_items(&mut self) -> Result<Vec<SValue>, SyntaxError> {
        let mut items = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(b')') {
                self.pos += 1;
                return Ok(items);
            }
            items.push(self.value()?);
            self.comma_or_close()?;
        }
    }

    /// After an item: a `,` (consumed) or the closing `)` (left).
    fn comma_or_close(&mut self) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        match self.peek() {
            Some(b',') => {
                self.pos += 1;
                Ok(())
            }
            Some(b')') => Ok(()),
            _ => Err(self.err_here(format!(
                "expected `,` or `)`, found {}",
                self.describe_here()
            ))),
        }
    }

    fn looks_like_field(&mut self) -> bool {
        let save = self.pos;
        let ok = if matches!(self.peek(), Some(c) if c == b'_' || c.is_ascii_alphabetic()) {
            self.ident();
            let _ = self.skip_ws();
            self.peek() == Some(b':')
        } else {
            false
        };
        self.pos = save;
        ok
    }

    fn ident(&mut self) -> String {
        let start = self.pos;
        while matches!(self.peek(), Some(c) if c == b'_' || c.is_ascii_alphanumeric()) {
            self.pos += 1;
        }
        self.text[start..self.pos].to_string()
    }

    fn number(&mut self) -> Result<SValue, SyntaxError> {
        let start = self.pos;
        if matches!(self.peek(), Some(b'-' | b'+')) {
            self.pos += 1;
        }
        let neg = self.s[start] == b'-';
        let rest = &self.s[self.pos..];
        let kind = if rest.starts_with(b"inf") {
            self.pos += 3;
            SKind::Float(if neg {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            })
        } else if rest.starts_with(b"NaN") {
            self.pos += 3;
            SKind::Float(f64::NAN)
        } else if rest.starts_with(b"0x") || rest.starts_with(b"0b") || rest.starts_with(b"0o") {
            SKind::Int(self.radix_int(start, neg)?)
        } else {
            self.decimal(start)?
        };
        Ok(SValue {
            kind,
            span: self.span(start),
        })
    }

    /// `0x..`, `0b..` or `0o..` (the sign already read).
    fn radix_int(&mut self, start: usize, neg: bool) -> Result<i64, SyntaxError> {
        let radix = match self.s[self.pos + 1] {
            b'x' => 16,
            b'b' => 2,
            _ => 8,
        };
        self.pos += 2;
        let ds = self.pos;
        while matches!(self.peek(), Some(c) if c.is_ascii_hexdigit() || c == b'_') {
            self.pos += 1;
        }
        let digits: String = self.text[ds..self.pos]
            .chars()
            .filter(|c| *c != '_')
            .collect();
        let v = i64::from_str_radix(&digits, radix)
            .map_err(|e| self.err_at(start, format!("invalid integer: {e}")))?;
        Ok(if neg { -v } else { v })
    }

    /// A decimal integer or float from `start` (sign included).
    fn decimal(&mut self, start: usize) -> Result<SKind, SyntaxError> {
        let mut is_float = false;
        while let Some(c) = self.peek() {
            match c {
                b'0'..=b'9' | b'_' => self.pos += 1,
                b'.' => {
                    is_float = true;
                    self.pos += 1
                }
                b'e' | b'E' => {
                    is_float = true;
                    self.pos += 1;
                    if matches!(self.peek(), Some(b'-' | b'+')) {
                        self.pos += 1;
                    }
                }
                _ => break,
            }
        }
        let lit: String = self.text[start..self.pos]
            .chars()
            .filter(|c| *c != '_')
            .collect();
        if is_float {
            lit.parse()
                .map(SKind::Float)
                .map_err(|_| self.err_at(start, format!("invalid number `{lit}`")))
        } else {
            lit.parse()
                .map(SKind::Int)
                .map_err(|_| self.err_at(start, format!("invalid integer `{lit}`")))
        }
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1;
        let mut out = String::new();
        loop {
            let rest = &self.text[self.pos..];
            let mut chars = rest.chars();
            let c = match chars.next() {
                None => return Err(self.err_at(start, "unterminated string")),
                Some(c) => c,
            };
            self.pos += c.len_utf8();
            match c {
                '"' => return Ok(out),
                '\\' => out.push(self.escape(start)?),
                c => out.push(c),
            }
        }
    }

    /// The character an escape after `\\` stands for (string starting at `start`).
    fn escape(&mut self, start: usize) -> Result<char, SyntaxError> {
        let e = self.text[self.pos..]
            .chars()
            .next()
            .ok_or_else(|| self.err_at(start, "unterminated string"))?;
        self.pos += e.len_utf8();
        Ok(match e {
            'n' => '\n',
            't' => '\t',
            'r' => '\r',
            '0' => '\0',
            '\\' => '\\',
            '"' => '"',
            '\'' => '\'',
            'u' => {
                let esc = self.pos - 2;
                if self.peek() != Some(b'{') {
                    return Err(self.err_at(esc, "expected `{` after \\u"));
                }
                let close = self.text[self.pos..]
                    .find('}')
                    .ok_or_else(|| self.err_at(esc, "unterminated \\u{..} escape"))?;
                let hex = &self.text[self.pos + 1..self.pos + close];
                let ch = u32::from_str_radix(hex, 16)
                    .ok()
                    .and_then(char::from_u32)
                    .ok_or_else(|| self.err_at(esc, "invalid \\u{..} escape"))?;
                self.pos += close + 1;
                ch
            }
            other => {
                return Err(self.err_at(
                    self.pos - 1 - other.len_utf8(),
                    format!("unknown escape `\\{other}`"),
                ))
            }
        })
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1; // r
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.pos += 1;
        }
        if self.peek() != Some(b'"') {
            return Err(self.err_at(start, "expected `\"` in raw string"));
        }
        self.pos += 1;
        let close: String = std::iter::once('"')
            .chain(std::iter::repeat_n('#', hashes))
            .collect();
        match self.text[self.pos..].find(&close) {
            None => Err(self.err_at(start, "unterminated raw string")),
            Some(i) => {
                let s = self.text[self.pos..self.pos + i].to_string();
                self.pos += i + close.len();
                Ok(s)
            }
        }
    }

    fn char_lit(&mut self) -> Result<SValue, SyntaxError> {
        let start = self.pos;
        self.pos += 1;
        let c = self.text[self.pos..]
            .chars()
            .next()
            .ok_or_else(|| self.err_at(start, "unterminated char"))?;
        self.pos += c.len_utf8();
        let c = if c == '\\' {
            let e = self.text[self.pos..]
                .chars()
                .next()
                .ok_or_else(|| self.err_at(start, "unterminated char"))?;
            self.pos += e.len_utf8();
            match e {
                'n' => '\n',
                't' => '\t',
                '\\' => '\\',
                '\'' => '\'',
                _ => return Err(self.err_at(start, "unknown escape in char")),
            }
        } else {
            c
        };
        if self.peek() != Some(b'\'') {
            return Err(self.err_at(start, "unterminated char"));
        }
        self.pos += 1;
        Ok(SValue {
            kind: SKind::Char(c),
            span: self.span(start),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> SValue {
        parse(s, 0).unwrap()
    }

    #[test]
    fn reads_structs_maps_lists() {
        let v = p(
            r#"Graph(version: 1, nodes: { "a": Node(op: "x", params: (s: 2.5, n: -3, b: true)) }, l: [1, 2,], t: (1, "a"))"#,
        );
        let (name, fields) = v.as_struct().unwrap();
        assert_eq!(name, Some("Graph"));
        assert_eq!(fields.len(), 4);
        assert_eq!(fields[0].1.kind, SKind::Int(1));
        match &fields[1].1.kind {
            SKind::Map(m) => assert_eq!(m[0].0.as_str(), Some("a")),
            _ => panic!(),
        }
        assert!(matches!(&fields[3].1.kind, SKind::Tuple(None, v) if v.len() == 2));
    }

    #[test]
    fn spans_point_at_values() {
        let text = "(a: 1,\n  b: \"hi\")";
        let v = p(text);
        let (_, f) = v.as_struct().unwrap();
        assert_eq!(&text[f[1].1.span.start..f[1].1.span.end], "\"hi\"");
        assert_eq!(&text[f[1].0.span.start..f[1].0.span.end], "b");
    }

    #[test]
    fn comments_and_raw_strings() {
        let v = p("/* a /* nested */ c */ ( // x\n s: r#\"q\"uote\"#, c: 'z', f: 1e-3, h: 0xff, n: NaN, i: -inf)");
        let (_, f) = v.as_struct().unwrap();
        assert_eq!(f[0].1.as_str(), Some("q\"uote"));
        assert_eq!(f[1].1.kind, SKind::Char('z'));
        assert_eq!(f[2].1.kind, SKind::Float(1e-3));
        assert_eq!(f[3].1.kind, SKind::Int(255));
        assert!(matches!(f[4].1.kind, SKind::Float(x) if x.is_nan()));
        assert_eq!(f[5].1.kind, SKind::Float(f64::NEG_INFINITY));
    }

    #[test]
    fn errors_carry_offsets() {
        let e = parse("(a: 1,\n b: )", 0).unwrap_err();
        assert_eq!(e.span.start, 11);
        assert!(parse("(a: 1, a: 2)", 0)
            .unwrap_err()
            .message
            .contains("twice"));
        assert!(parse("\"abc", 0)
            .unwrap_err()
            .message
            .contains("unterminated"));
        assert!(parse("[1 2]", 0).is_err());
        assert!(parse("(a: 1) x", 0).is_err());
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let s = "[".repeat(100_000);
        assert!(parse(&s, 0).unwrap_err().message.contains("nesting"));
    }
}
