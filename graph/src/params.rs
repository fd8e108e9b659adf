//! Typed node params: a schema per field (kind, default, range, doc) and typed
//! structs generated from it by [`params!`](crate::params).
//!
//! A node's params are one struct. The [`params!`](crate::params) macro writes the
//! struct, its schema ([`ParamSpec`] per field) and its conversion from a validated
//! [`ParamMap`]. The same schema drives validation, `inkgraph nodes describe` and
//! the canonical bytes that enter cache keys (floats by bit pattern, fields sorted
//! by name, so param order in a file never matters).

use std::any::Any;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use serde::Serialize;

/// A param value after validation.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    FloatList(Vec<f64>),
    IntList(Vec<i64>),
    StrList(Vec<String>),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Int(i) => write!(f, "{i}"),
            ParamValue::Float(x) => write!(f, "{x:?}"),
            ParamValue::Str(s) => write!(f, "{s:?}"),
            ParamValue::FloatList(v) => write!(f, "{v:?}"),
            ParamValue::IntList(v) => write!(f, "{v:?}"),
            ParamValue::StrList(v) => write!(f, "{v:?}"),
        }
    }
}

impl ParamValue {
    /// Canonical bytes for hashing: a tag, then the value (floats by bit pattern).
    pub fn hash_into(&self, h: &mut blake3::Hasher) {
        match self {
            ParamValue::Bool(b) => {
                h.update(&[1, *b as u8]);
            }
            ParamValue::Int(i) => {
                h.update(&[2]);
                h.update(&i.to_le_bytes());
            }
            ParamValue::Float(x) => {
                h.update(&[3]);
                // -0.0 and 0.0 are the same param.
                let x = if *x == 0.0 { 0.0f64 } else { *x };
                h.update(&x.to_bits().to_le_bytes());
            }
            ParamValue::Str(s) => {
                h.update(&[4]);
                h.update(&(s.len() as u64).to_le_bytes());
                h.update(s.as_bytes());
            }
            ParamValue::FloatList(v) => {
                h.update(&[5]);
                h.update(&(v.len() as u64).to_le_bytes());
                for x in v {
                    h.update(&x.to_bits().to_le_bytes());
                }
            }
            ParamValue::IntList(v) => {
                h.update(&[6]);
                h.update(&(v.len() as u64).to_le_bytes());
                for x in v {
                    h.update(&x.to_le_bytes());
                }
            }
            ParamValue::StrList(v) => {
                h.update(&[7]);
                h.update(&(v.len() as u64).to_le_bytes());
                for s in v {
                    h.update(&(s.len() as u64).to_le_bytes());
                    h.update(s.as_bytes());
                }
            }
        }
    }
}

/// What kind of value a param holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamKind {
    Bool,
    Int,
    Float,
    Str,
    /// A path to an input file (or a glob of files), resolved relative to the graph
    /// file. The file's *content hash* enters cache keys, not the path.
    Path,
    FloatList,
    IntList,
    StrList,
}

impl ParamKind {
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Bool => "bool",
            ParamKind::Int => "int",
            ParamKind::Float => "float",
            ParamKind::Str => "string",
            ParamKind::Path => "path",
            ParamKind::FloatList => "list of floats",
            ParamKind::IntList => "list of ints",
            ParamKind::StrList => "list of strings",
        }
    }
}

/// Schema of one param field.
#[derive(Debug, Clone, Serialize)]
pub struct ParamSpec {
    pub name: &'static str,
    pub kind: ParamKind,
    /// `None`: the param is required.
    pub default: Option<ParamValue>,
    /// Inclusive lower bound (numbers, and each element of number lists).
    pub min: Option<f64>,
    /// Inclusive upper bound.
    pub max: Option<f64>,
    /// Allowed values of a string param (empty: any).
    pub choices: Vec<&'static str>,
    /// Extra rule checked after the range, e.g. "odd" for patch sizes.
    pub rule: Option<ParamRule>,
    pub doc: String,
}

/// Extra per-param rules beyond a range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamRule {
    /// An odd integer.
    Odd,
    /// A list that must not be empty.
    NonEmpty,
}

/// Validated params of one node: every field present (defaults filled in).
pub type ParamMap = BTreeMap<String, ParamValue>;

/// A node's params after validation: the map (what keys, `explain` and reports
/// read; it derefs to [`ParamMap`]) and the op's typed params struct, converted
/// once, at validation. The run gets the struct; nothing parses params again.
#[derive(Clone)]
pub struct NodeParams {
    map: ParamMap,
    typed: Arc<dyn Any + Send + Sync>,
}

impl NodeParams {
    /// Convert a validated map into `P` once.
    pub fn new<P: Params>(map: ParamMap) -> Result<NodeParams, MissingParam> {
        let typed = Arc::new(P::from_map(&map)?);
        Ok(NodeParams { map, typed })
    }

    pub fn map(&self) -> &ParamMap {
        &self.map
    }

    /// The typed struct, when it is a `P`.
    pub fn typed<P: Params>(&self) -> Option<&P> {
        self.typed.downcast_ref::<P>()
    }
}

impl std::ops::Deref for NodeParams {
    type Target = ParamMap;
    fn deref(&self) -> &ParamMap {
        &self.map
    }
}

impl<'a> IntoIterator for &'a NodeParams {
    type Item = (&'a String, &'a ParamValue);
    type IntoIter = std::collections::btree_map::Iter<'a, String, ParamValue>;
    fn into_iter(self) -> Self::IntoIter {
        self.map.iter()
    }
}

impl fmt::Debug for NodeParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.map.fmt(f)
    }
}

/// A param a typed params struct needs is missing from a map, or of another kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("param `{0}` is missing or of the wrong kind")]
pub struct MissingParam(pub &'static str);

/// Why a param value was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamProblem {
    WrongKind {
        expected: ParamKind,
        found: String,
    },
    OutOfRange {
        value: String,
        min: Option<f64>,
        max: Option<f64>,
    },
    NotFinite,
    NotAChoice {
        value: String,
        choices: Vec<&'static str>,
    },
    Rule(ParamRule, String),
}

impl std::error::Error for ParamProblem {}

impl fmt::Display for ParamProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamProblem::WrongKind { expected, found } => {
                write!(f, "expected {}, found {found}", expected.name())
            }
            ParamProblem::OutOfRange { value, min, max } => {
                write!(f, "value {value} is out of range ")?;
                match (min, max) {
                    (Some(a), Some(b)) => write!(f, "[{a}, {b}]"),
                    (Some(a), None) => write!(f, "(must be >= {a})"),
                    (None, Some(b)) => write!(f, "(must be <= {b})"),
                    (None, None) => Ok(()),
                }
            }
            ParamProblem::NotFinite => write!(f, "NaN and infinite values are not allowed"),
            ParamProblem::NotAChoice { value, choices } => {
                write!(f, "{value:?} is not one of {choices:?}")
            }
            ParamProblem::Rule(ParamRule::Odd, v) => write!(f, "value {v} must be odd"),
            ParamProblem::Rule(ParamRule::NonEmpty, _) => write!(f, "the list must not be empty"),
        }
    }
}

impl ParamSpec {
    /// Check a value's range, finiteness, choices and rule.
    pub fn check(&self, v: &ParamValue) -> Result<(), ParamProblem> {
        let range = |x: f64| -> Result<(), ParamProblem> {
            if !x.is_finite() {
                return Err(ParamProblem::NotFinite);
            }
            if self.min.is_some_and(|m| x < m) || self.max.is_some_and(|m| x > m) {
                return Err(ParamProblem::OutOfRange {
                    value: fmt_num(x),
                    min: self.min,
                    max: self.max,
                });
            }
            Ok(())
        };
        match v {
            ParamValue::Int(i) => {
                range(*i as f64)?;
                if self.rule == Some(ParamRule::Odd) && i % 2 == 0 {
                    return Err(ParamProblem::Rule(ParamRule::Odd, i.to_string()));
                }
            }
            ParamValue::Float(x) => range(*x)?,
            ParamValue::FloatList(xs) => {
                xs.iter().try_for_each(|x| range(*x))?;
                if self.rule == Some(ParamRule::NonEmpty) && xs.is_empty() {
                    return Err(ParamProblem::Rule(ParamRule::NonEmpty, String::new()));
                }
            }
            ParamValue::IntList(xs) => xs.iter().try_for_each(|x| range(*x as f64))?,
            ParamValue::Str(s) => {
                if !self.choices.is_empty() && !self.choices.contains(&s.as_str()) {
                    return Err(ParamProblem::NotAChoice {
                        value: s.clone(),
                        choices: self.choices.clone(),
                    });
                }
            }
            ParamValue::Bool(_) | ParamValue::StrList(_) => {}
        }
        Ok(())
    }
}

fn fmt_num(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x}")
    }
}

/// A Rust type usable as a param field.
pub trait ParamType: Sized {
    const KIND: ParamKind;
    fn to_param(&self) -> ParamValue;
    /// Convert a validated value (its kind already checked against `KIND`).
    fn from_param(v: &ParamValue) -> Option<Self>;
    /// The allowed names of a [`Choice`] (empty: any value of the kind).
    fn choices() -> Vec<&'static str> {
        Vec::new()
    }
}

/// A choice param: a Rust enum whose variants have the names written in RON.
/// Declare one with [`choice!`](crate::choice); validation lists [`Choice::NAMES`]
/// when a name is not one of them, and the key bytes are those of the name.
pub trait Choice: Sized + Copy + 'static {
    /// Every variant's name, in declaration order.
    const NAMES: &'static [&'static str];
    fn name(self) -> &'static str;
    fn from_name(name: &str) -> Option<Self>;
}

/// Declare a choice enum: each variant with its RON name.
///
/// ```
/// inkgraph_graph::choice! {
///     /// Border handling.
///     pub enum Border { Reflect = "reflect", Clamp = "clamp" }
/// }
/// use inkgraph_graph::params::{Choice, ParamType};
/// assert_eq!(Border::from_name("clamp"), Some(Border::Clamp));
/// assert_eq!(Border::Reflect.name(), "reflect");
/// assert_eq!(<Border as ParamType>::choices(), ["reflect", "clamp"]);
/// ```
#[macro_export]
macro_rules! choice {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $var:ident = $s:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $name {
            $( $(#[$vmeta])* #[doc = concat!("`\"", $s, "\"`")] $var, )+
        }

        impl $crate::params::Choice for $name {
            const NAMES: &'static [&'static str] = &[$($s),+];
            fn name(self) -> &'static str {
                match self {
                    $( $name::$var => $s, )+
                }
            }
            fn from_name(name: &str) -> Option<Self> {
                $( if name == $s { return Some($name::$var); } )+
                None
            }
        }

        impl $crate::params::ParamType for $name {
            const KIND: $crate::params::ParamKind = $crate::params::ParamKind::Str;
            fn to_param(&self) -> $crate::params::ParamValue {
                $crate::params::ParamValue::Str(
                    <$name as $crate::params::Choice>::name(*self).to_string(),
                )
            }
            fn from_param(v: &$crate::params::ParamValue) -> Option<Self> {
                match v {
                    $crate::params::ParamValue::Str(s) => {
                        <$name as $crate::params::Choice>::from_name(s)
                    }
                    _ => None,
                }
            }
            fn choices() -> Vec<&'static str> {
                <$name as $crate::params::Choice>::NAMES.to_vec()
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(<$name as $crate::params::Choice>::name(*self))
            }
        }
    };
}

macro_rules! param_type {
    ($t:ty, $kind:ident, $var:ident, |$x:ident| $to:expr, |$y:ident| $from:expr) => {
        impl ParamType for $t {
            const KIND: ParamKind = ParamKind::$kind;
            fn to_param(&self) -> ParamValue {
                let $x = self;
                ParamValue::$var($to)
            }
            fn from_param(v: &ParamValue) -> Option<Self> {
                match v {
                    ParamValue::$var($y) => $from,
                    _ => None,
                }
            }
        }
    };
}

param_type!(bool, Bool, Bool, |x| *x, |y| Some(*y));
param_type!(f64, Float, Float, |x| *x, |y| Some(*y));
param_type!(f32, Float, Float, |x| *x as f64, |y| Some(*y as f32));
param_type!(i64, Int, Int, |x| *x, |y| Some(*y));
param_type!(u32, Int, Int, |x| *x as i64, |y| u32::try_from(*y).ok());
param_type!(u64, Int, Int, |x| *x as i64, |y| u64::try_from(*y).ok());
param_type!(usize, Int, Int, |x| *x as i64, |y| usize::try_from(*y).ok());
param_type!(String, Str, Str, |x| x.clone(), |y| Some(y.clone()));
param_type!(Vec<f64>, FloatList, FloatList, |x| x.clone(), |y| Some(
    y.clone()
));
param_type!(Vec<i64>, IntList, IntList, |x| x.clone(), |y| Some(
    y.clone()
));
param_type!(Vec<String>, StrList, StrList, |x| x.clone(), |y| Some(
    y.clone()
));

/// A path param: an input file or glob, relative to the graph file. The engine
/// resolves it to an absolute path before the node runs and hashes the file
/// content into the cache keys.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FilePath(pub String);

impl ParamType for FilePath {
    const KIND: ParamKind = ParamKind::Path;
    fn to_param(&self) -> ParamValue {
        ParamValue::Str(self.0.clone())
    }
    fn from_param(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Str(s) => Some(FilePath(s.clone())),
            _ => None,
        }
    }
}

impl FilePath {
    pub fn as_path(&self) -> &std::path::Path {
        std::path::Path::new(&self.0)
    }
}

/// A typed params struct. Written by [`params!`](crate::params).
pub trait Params: Sized + Send + Sync + 'static {
    fn schema() -> Vec<ParamSpec>;
    fn from_map(map: &ParamMap) -> Result<Self, MissingParam>;
}

/// Params of nodes that take none.
#[derive(Debug, Clone, Default)]
pub struct NoParams;

impl Params for NoParams {
    fn schema() -> Vec<ParamSpec> {
        Vec::new()
    }
    fn from_map(_: &ParamMap) -> Result<Self, MissingParam> {
        Ok(NoParams)
    }
}

/// Declare a typed params struct with its schema.
///
/// ```
/// inkgraph_graph::params! {
///     /// Params of a blur.
///     pub struct BlurParams {
///         /// Standard deviation in pixels.
///         sigma: f64 = 2.0, min = 0.0, max = 100.0;
///         /// Border handling.
///         border: String = "reflect".to_string(), choices = ["reflect", "clamp"];
///         /// Kernel size (odd).
///         size: i64 = 5, min = 3.0, rule = Odd;
///         /// Input file (required: no default).
///         path: inkgraph_graph::params::FilePath;
///     }
/// }
/// let s = <BlurParams as inkgraph_graph::params::Params>::schema();
/// assert_eq!(s[0].name, "sigma");
/// assert!(s[3].default.is_none());
/// ```
#[macro_export]
macro_rules! params {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:expr])*
                $field:ident : $ty:ty $(= $default:expr)?
                    $(, min = $min:expr)? $(, max = $max:expr)?
                    $(, choices = [$($choice:expr),* $(,)?])?
                    $(, rule = $rule:ident)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone)]
        $vis struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl $crate::params::Params for $name {
            fn schema() -> Vec<$crate::params::ParamSpec> {
                vec![$(
                    $crate::params::ParamSpec {
                        name: stringify!($field),
                        kind: <$ty as $crate::params::ParamType>::KIND,
                        default: $crate::__param_default!($ty $(, $default)?),
                        min: $crate::__opt!($($min as f64)?),
                        max: $crate::__opt!($($max as f64)?),
                        choices: {
                            let listed: Vec<&'static str> = vec![$($($choice),*)?];
                            if listed.is_empty() {
                                <$ty as $crate::params::ParamType>::choices()
                            } else {
                                listed
                            }
                        },
                        rule: $crate::__opt!($($crate::params::ParamRule::$rule)?),
                        doc: {
                            let lines: Vec<&str> = vec![$($doc),*];
                            lines.iter().map(|l| l.trim()).collect::<Vec<_>>().join(" ")
                        },
                    },
                )*]
            }

            fn from_map(map: &$crate::params::ParamMap) -> Result<Self, $crate::params::MissingParam> {
                Ok($name {
                    $(
                        $field: map
                            .get(stringify!($field))
                            .and_then(<$ty as $crate::params::ParamType>::from_param)
                            .ok_or($crate::params::MissingParam(stringify!($field)))?,
                    )*
                })
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __param_default {
    ($ty:ty) => {
        None
    };
    ($ty:ty, $d:expr) => {{
        let d: $ty = $d;
        Some(<$ty as $crate::params::ParamType>::to_param(&d))
    }};
}

#[doc(hidden)]
#[macro_export]
macro_rules! __opt {
    () => {
        None
    };
    ($e:expr) => {
        Some($e)
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    crate::params! {
        /// Test params.
        pub struct P {
            /// Sigma.
            /// Second line.
            sigma: f64 = 1.5, min = 0.0, max = 10.0;
            /// Size.
            size: i64 = 5, min = 3, rule = Odd;
            /// Mode.
            mode: String = "a".into(), choices = ["a", "b"];
            /// Required path.
            path: FilePath;
        }
    }

    #[test]
    fn schema_and_checks() {
        let s = P::schema();
        assert_eq!(s.len(), 4);
        assert_eq!(s[0].doc, "Sigma. Second line.");
        assert_eq!(s[0].default, Some(ParamValue::Float(1.5)));
        assert!(s[3].default.is_none());
        assert!(matches!(
            s[0].check(&ParamValue::Float(11.0)),
            Err(ParamProblem::OutOfRange { .. })
        ));
        assert!(matches!(
            s[0].check(&ParamValue::Float(f64::NAN)),
            Err(ParamProblem::NotFinite)
        ));
        assert!(matches!(
            s[1].check(&ParamValue::Int(4)),
            Err(ParamProblem::Rule(ParamRule::Odd, _))
        ));
        assert!(s[2].check(&ParamValue::Str("c".into())).is_err());
        let mut m = ParamMap::new();
        for spec in &s {
            if let Some(d) = &spec.default {
                m.insert(spec.name.into(), d.clone());
            }
        }
        assert!(P::from_map(&m).is_err());
        m.insert("path".into(), ParamValue::Str("x.png".into()));
        let p = P::from_map(&m).unwrap();
        assert_eq!(
            (p.sigma, p.size, p.mode.as_str(), p.path.0.as_str()),
            (1.5, 5, "a", "x.png")
        );
    }
}
