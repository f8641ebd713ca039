//! The parameter registry: every numeric parameter of the model is declared
//! once, beside the law that uses it, with its unit, its valid range, its
//! default and the source of that default ([`parameters!`]).
//!
//! The declaration is what every reader of a parameter reads:
//!
//! - scenario and sweep files: the numeric tables (`[material]`, `[muscle]`,
//!   `[solver]`, `[contact]`, ...) are read key by key through the sets of
//!   their section ([`apply_table`]), with the range checked and the line
//!   named;
//! - [`crate::model::Model::new`] checks the same ranges on a configuration
//!   built in code ([`ParamSet::validate`]);
//! - the calibration takes its free and fixed parameters, their units and
//!   their default bounds from here ([`crate::model::ModelConfig::param`]);
//! - the GPU backend packs each term's set into the f32 twin that its WGSL
//!   reads (the `gpu` clause of [`parameters!`]);
//! - `glossa params` and `docs/parameters.md` list them ([`markdown_table`]).
//!
//! A parameter is one of: a real number (`f64`), an integer (`u32`), a
//! switch (`bool`), an optional real (`Option<f64>`, absent: not used) or a
//! fixed-length vector of reals (`[f64; N]`, the range applying to each
//! component).

use std::fmt::Write as _;

/// The valid values of a parameter: an interval, each end open or closed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Whether `max` itself is excluded.
    pub max_open: bool,
}

impl Range {
    /// [min, max].
    pub const fn closed(min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            min_open: false,
            max_open: false,
        }
    }

    /// (min, max].
    pub const fn open_closed(min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            min_open: true,
            max_open: false,
        }
    }

    /// [min, max).
    pub const fn closed_open(min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            min_open: false,
            max_open: true,
        }
    }

    /// (min, max).
    pub const fn open(min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            min_open: true,
            max_open: true,
        }
    }

    /// Any finite number.
    pub const FINITE: Range = Range::closed(f64::MIN, f64::MAX);

    /// Whether `x` is inside (NaN never is).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.min_open {
            x > self.min
        } else {
            x >= self.min
        };
        let below = if self.max_open {
            x < self.max
        } else {
            x <= self.max
        };
        above && below && x.is_finite()
    }

    /// The interval as text, e.g. "in (0, 1]" or "finite".
    pub fn describe(&self) -> String {
        if *self == Range::FINITE {
            return "finite".into();
        }
        format!(
            "in {}{}, {}{}",
            if self.min_open { "(" } else { "[" },
            short_number(self.min),
            short_number(self.max),
            if self.max_open { ")" } else { "]" }
        )
    }

    /// A value chosen inside the interval, away from its ends where it can
    /// (for tests that need a valid value of every parameter).
    pub fn interior(&self) -> f64 {
        let (lo, hi) = (self.min.max(-1e6), self.max.min(1e6));
        if lo <= 0.0 && hi >= 0.0 && !(self.min_open && self.min == 0.0) {
            0.5 * (lo.max(-1.0) + hi.min(1.0))
        } else {
            0.5 * (lo + hi)
        }
    }
}

/// A number as a short text: 0.5, 1e-05 as 1e-5, 1000000 as 1e6.
pub fn short_number(x: f64) -> String {
    if x == f64::MAX {
        return "inf".into();
    }
    if x == f64::MIN {
        return "-inf".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        let s = format!("{x:e}");
        s.replace("e0", "e").replace("e-0", "e-")
    } else {
        format!("{x}")
    }
}

/// The type of a parameter's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A real number.
    Real,
    /// A non-negative integer.
    Integer,
    /// true or false (written as 1 and 0 in generic code).
    Switch,
    /// A real number that may be absent.
    Optional,
    /// N real numbers.
    Vector(usize),
}

impl Kind {
    fn describe(self) -> String {
        match self {
            Kind::Real => "real".into(),
            Kind::Integer => "integer".into(),
            Kind::Switch => "true/false".into(),
            Kind::Optional => "real, optional".into(),
            Kind::Vector(n) => format!("{n} reals"),
        }
    }
}

/// One parameter's declaration.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// The key as written in files (`c10_pa`): its unit in its name.
    pub key: &'static str,
    /// The short name the calibration also accepts (`c10`); a vector's
    /// components are its short name followed by 1, 2, ... (`g1`).
    pub short: Option<&'static str>,
    pub unit: &'static str,
    pub range: Range,
    pub kind: Kind,
    /// Where the default comes from.
    pub source: &'static str,
    /// What it is (the doc comment of its field).
    pub doc: &'static str,
}

/// A value that a parameter set stores: read and written as reals.
pub trait ParamValue {
    const KIND: Kind;
    /// The value's components (none for an absent optional).
    fn components(&self) -> Vec<f64>;
    /// Sets it from its components; the message says why they do not fit.
    fn set_components(&mut self, x: &[f64]) -> Result<(), String>;
}

impl ParamValue for f64 {
    const KIND: Kind = Kind::Real;
    fn components(&self) -> Vec<f64> {
        vec![*self]
    }
    fn set_components(&mut self, x: &[f64]) -> Result<(), String> {
        match x {
            [v] => {
                *self = *v;
                Ok(())
            }
            _ => Err("expected one number".into()),
        }
    }
}

impl ParamValue for u32 {
    const KIND: Kind = Kind::Integer;
    fn components(&self) -> Vec<f64> {
        vec![*self as f64]
    }
    fn set_components(&mut self, x: &[f64]) -> Result<(), String> {
        match x {
            [v] if v.fract() == 0.0 && *v >= 0.0 && *v <= u32::MAX as f64 => {
                *self = *v as u32;
                Ok(())
            }
            [v] => Err(format!("{v} is not a whole number in [0, {}]", u32::MAX)),
            _ => Err("expected one whole number".into()),
        }
    }
}

impl ParamValue for bool {
    const KIND: Kind = Kind::Switch;
    fn components(&self) -> Vec<f64> {
        vec![if *self { 1.0 } else { 0.0 }]
    }
    fn set_components(&mut self, x: &[f64]) -> Result<(), String> {
        match x {
            [v] if *v == 0.0 || *v == 1.0 => {
                *self = *v == 1.0;
                Ok(())
            }
            _ => Err("expected true or false".into()),
        }
    }
}

impl ParamValue for Option<f64> {
    const KIND: Kind = Kind::Optional;
    fn components(&self) -> Vec<f64> {
        self.iter().copied().collect()
    }
    fn set_components(&mut self, x: &[f64]) -> Result<(), String> {
        match x {
            [] => {
                *self = None;
                Ok(())
            }
            [v] => {
                *self = Some(*v);
                Ok(())
            }
            _ => Err("expected one number".into()),
        }
    }
}

impl<const N: usize> ParamValue for [f64; N] {
    const KIND: Kind = Kind::Vector(N);
    fn components(&self) -> Vec<f64> {
        self.to_vec()
    }
    fn set_components(&mut self, x: &[f64]) -> Result<(), String> {
        if x.len() != N {
            return Err(format!("expected {N} numbers, got {}", x.len()));
        }
        self.copy_from_slice(x);
        Ok(())
    }
}

/// Why a parameter was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A value outside the parameter's range.
    #[error("{key} = {} is out of range: it must be {rule}", short_number(*.value))]
    OutOfRange {
        key: String,
        value: f64,
        rule: String,
    },
    /// No parameter of that name.
    #[error("unknown parameter '{key}' (known: {known})")]
    Unknown { key: String, known: String },
    /// The value has the wrong shape or type.
    #[error("{key}: {message}")]
    Malformed { key: String, message: String },
    /// Values that are each in range but do not go together.
    #[error("{message}")]
    Inconsistent { message: String },
}

impl ParamError {
    /// The error with its key qualified by the section it is read in
    /// (`c10_pa` -> `material.c10_pa`).
    pub fn in_section(self, section: &str) -> ParamError {
        match self {
            ParamError::OutOfRange { key, value, rule } => ParamError::OutOfRange {
                key: format!("{section}.{key}"),
                value,
                rule,
            },
            ParamError::Unknown { key, known } => ParamError::Unknown {
                key: format!("{section}.{key}"),
                known,
            },
            ParamError::Malformed { key, message } => ParamError::Malformed {
                key: format!("{section}.{key}"),
                message,
            },
            other => other,
        }
    }
}

/// A set of parameters declared with [`parameters!`]: its specs, and its
/// values read and written by key.
pub trait ParamSet {
    /// Every parameter of the set, in declaration order.
    fn specs(&self) -> &'static [ParamSpec];
    /// The components of parameter `key` (None: not of this set).
    fn get(&self, key: &str) -> Option<Vec<f64>>;
    /// Sets parameter `key` without checking its range (None: not of this
    /// set; Some(Err): the components do not fit its type).
    fn set_unchecked(&mut self, key: &str, x: &[f64]) -> Option<Result<(), String>>;

    /// The spec of `key`, if it is of this set.
    fn spec(&self, key: &str) -> Option<&'static ParamSpec> {
        self.specs().iter().find(|s| s.key == key)
    }

    /// Sets parameter `key` to `x` after checking its range.
    fn set(&mut self, key: &str, x: &[f64]) -> Result<(), ParamError> {
        let spec = self.spec(key).ok_or_else(|| ParamError::Unknown {
            key: key.into(),
            known: known_keys(self.specs()),
        })?;
        check(spec, x)?;
        match self.set_unchecked(key, x) {
            Some(Ok(())) => Ok(()),
            Some(Err(message)) => Err(ParamError::Malformed {
                key: key.into(),
                message,
            }),
            None => unreachable!("a spec without a field"),
        }
    }

    /// Checks every parameter's range; the error names the first outside.
    fn validate(&self) -> Result<(), ParamError> {
        for spec in self.specs() {
            let x = self.get(spec.key).expect("every spec has a field");
            check(spec, &x)?;
        }
        Ok(())
    }
}

/// Checks the components `x` of the parameter of `spec` against its range.
pub fn check(spec: &ParamSpec, x: &[f64]) -> Result<(), ParamError> {
    if spec.kind == Kind::Switch {
        return Ok(());
    }
    for &v in x {
        if !spec.range.contains(v) {
            return Err(ParamError::OutOfRange {
                key: spec.key.into(),
                value: v,
                rule: format!(
                    "{}{}",
                    spec.range.describe(),
                    if spec.unit.is_empty() || spec.unit == "-" {
                        String::new()
                    } else {
                        format!(" {}", spec.unit)
                    }
                ),
            });
        }
    }
    Ok(())
}

/// The keys of some specs, for messages.
pub fn known_keys(specs: &[ParamSpec]) -> String {
    specs.iter().map(|s| s.key).collect::<Vec<_>>().join(", ")
}

/// Finds the set and the parameter of `key` among `sets` (the sets of one
/// section of a file).
pub fn find<'a>(
    sets: &'a mut [&mut dyn ParamSet],
    key: &str,
) -> Option<(&'a mut dyn ParamSet, &'static ParamSpec)> {
    for set in sets.iter_mut() {
        if let Some(spec) = set.spec(key) {
            return Some((&mut **set, spec));
        }
    }
    None
}

/// Where a value of a table came from, for messages: the dotted key.
pub type KeyPath = String;

/// Why a table could not be applied: the dotted key and the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// The dotted key (`material.c10_pa`), or the section for an unknown key.
    pub key: KeyPath,
    pub message: String,
}

/// Applies the keys of a TOML table to the parameter sets of its section
/// `section` (e.g. `material`): each key must belong to one of the sets,
/// have a value of its type and lie in its range. Keys in `skip` are left
/// to the caller (sub-tables and non-numeric keys).
pub fn apply_table(
    section: &str,
    table: &toml::Table,
    sets: &mut [&mut dyn ParamSet],
    skip: &[&str],
) -> Result<(), TableError> {
    for (key, value) in table {
        if skip.contains(&key.as_str()) {
            continue;
        }
        let path = format!("{section}.{key}");
        let known: Vec<&str> = sets
            .iter()
            .flat_map(|s| s.specs().iter().map(|p| p.key))
            .chain(skip.iter().copied())
            .collect();
        let Some((set, spec)) = find(sets, key) else {
            return Err(TableError {
                key: path,
                message: format!(
                    "unknown key '{key}' in [{section}] (known: {})",
                    known.join(", ")
                ),
            });
        };
        let x = components_of(value, spec.kind).map_err(|message| TableError {
            key: path.clone(),
            message,
        })?;
        set.set(key, &x).map_err(|e| TableError {
            key: path,
            message: match e {
                ParamError::OutOfRange { value, rule, .. } => {
                    format!("{} is out of range: it must be {rule}", short_number(value))
                }
                other => other.to_string(),
            },
        })?;
    }
    Ok(())
}

/// The components of a TOML value for a parameter of kind `kind`.
fn components_of(value: &toml::Value, kind: Kind) -> Result<Vec<f64>, String> {
    let number = |v: &toml::Value| -> Result<f64, String> {
        match v {
            toml::Value::Float(x) => Ok(*x),
            toml::Value::Integer(i) => Ok(*i as f64),
            other => Err(format!("expected a number, found {}", other.type_str())),
        }
    };
    match kind {
        Kind::Switch => match value {
            toml::Value::Boolean(b) => Ok(vec![if *b { 1.0 } else { 0.0 }]),
            other => Err(format!(
                "expected true or false, found {}",
                other.type_str()
            )),
        },
        Kind::Integer => match value {
            toml::Value::Integer(i) if *i >= 0 && *i <= u32::MAX as i64 => Ok(vec![*i as f64]),
            toml::Value::Integer(i) => Err(format!("{i} is not in [0, {}]", u32::MAX)),
            other => Err(format!(
                "expected a whole number, found {}",
                other.type_str()
            )),
        },
        Kind::Real | Kind::Optional => Ok(vec![number(value)?]),
        Kind::Vector(n) => match value {
            toml::Value::Array(a) if a.len() == n => a.iter().map(number).collect(),
            toml::Value::Array(a) => Err(format!("expected {n} numbers, found {}", a.len())),
            other => Err(format!(
                "expected an array of {n} numbers, found {}",
                other.type_str()
            )),
        },
    }
}

/// The rows of a markdown table of `sets` under `section`: key, unit,
/// range, default, source, what it is.
pub fn markdown_table(section: &str, sets: &[&dyn ParamSet], out: &mut String) {
    for set in sets {
        for spec in set.specs() {
            let default = set.get(spec.key).unwrap_or_default();
            let default = match spec.kind {
                Kind::Switch => (default.first() == Some(&1.0)).to_string(),
                Kind::Optional if default.is_empty() => "none".into(),
                Kind::Vector(_) => format!(
                    "[{}]",
                    default
                        .iter()
                        .map(|x| short_number(*x))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                _ => short_number(default[0]),
            };
            let range = match spec.kind {
                Kind::Switch => "true, false".into(),
                _ => spec.range.describe(),
            };
            let _ = writeln!(
                out,
                "| `{section}.{}`{} | {} | {} ({}) | {} | {} | {} |",
                spec.key,
                match (spec.short, spec.kind) {
                    (Some(s), Kind::Vector(n)) => format!(" (`{s}1` to `{s}{n}`)"),
                    (Some(s), _) => format!(" (`{s}`)"),
                    (None, _) => String::new(),
                },
                if spec.unit.is_empty() { "-" } else { spec.unit },
                range,
                spec.kind.describe(),
                default,
                spec.doc.split_whitespace().collect::<Vec<_>>().join(" "),
                spec.source
            );
        }
    }
}

/// Declares a parameter set once: the struct (with serde, `Default` and
/// [`ParamSet`]), each field with its default, unit, range and source.
///
/// ```ignore
/// parameters! {
///     /// The Yeoh polynomial.
///     pub struct YeohParams {
///         /// C10.
///         c10_pa: f64 = 192.0, unit "Pa", range Range::closed(1e-3, 1e9),
///             source "Gerard et al. (2005)", short "c10";
///     }
///     gpu YeohGpu;
/// }
/// ```
///
/// With `gpu NAME;` (every field an `f64`), it also declares `NAME`, the
/// `#[repr(C)]` f32 twin of the set that the term's WGSL declares under
/// the same field names (padded to 16 bytes with `_pad` words, as the
/// uniform layout wants), and `fn gpu(&self) -> NAME`.
macro_rules! parameters {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident: $ty:ty = $default:expr,
                    unit $unit:literal, range $range:expr, source $source:literal
                    $(, short $short:literal)? ;
            )*
        }
        gpu $gpu:ident;
    ) => {
        $crate::params::parameters! {
            $(#[$meta])*
            $vis struct $name {
                $(
                    $(#[doc = $doc])*
                    $field: $ty = $default,
                        unit $unit, range $range, source $source
                        $(, short $short)? ;
                )*
            }
        }
        $crate::params::parameters!(@gpu $name, $gpu, $($field),*);
    };
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident: $ty:ty = $default:expr,
                    unit $unit:literal, range $range:expr, source $source:literal
                    $(, short $short:literal)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                pub $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    $($field: $default,)*
                }
            }
        }

        impl $crate::params::ParamSet for $name {
            fn specs(&self) -> &'static [$crate::params::ParamSpec] {
                const SPECS: &[$crate::params::ParamSpec] = &[
                    $(
                        $crate::params::ParamSpec {
                            key: stringify!($field),
                            short: $crate::params::parameters!(@short $($short)?),
                            unit: $unit,
                            range: $range,
                            kind: <$ty as $crate::params::ParamValue>::KIND,
                            source: $source,
                            doc: concat!($($doc, "\n",)*),
                        },
                    )*
                ];
                SPECS
            }

            fn get(&self, key: &str) -> Option<Vec<f64>> {
                match key {
                    $(stringify!($field) => Some($crate::params::ParamValue::components(&self.$field)),)*
                    _ => None,
                }
            }

            fn set_unchecked(&mut self, key: &str, x: &[f64]) -> Option<Result<(), String>> {
                match key {
                    $(stringify!($field) => Some($crate::params::ParamValue::set_components(&mut self.$field, x)),)*
                    _ => None,
                }
            }
        }
    };
    (@short) => { None };
    (@short $s:literal) => { Some($s) };
    (@gpu $name:ident, $gpu:ident, $($field:ident),*) => {
        #[doc = concat!("The f32 twin of [`", stringify!($name), "`] in its WGSL (the same field names; KEEP IN SYNC, checked by the layout test).")]
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $gpu {
            $(pub $field: f32,)*
            /// Padding to a multiple of 16 bytes (the uniform layout).
            pub _pad: [u32; $crate::params::parameters!(@pad $($field),*)],
        }

        impl $name {
            /// The f32 twin the GPU reads.
            pub fn gpu(&self) -> $gpu {
                $gpu {
                    $($field: self.$field as f32,)*
                    _pad: Default::default(),
                }
            }
        }

        impl $gpu {
            /// Each member's name and byte offset, for the layout test.
            pub fn members() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($field), std::mem::offset_of!($gpu, $field)),)*]
            }
        }
    };
    (@pad $($field:ident),*) => {
        (4 - [$(stringify!($field)),*].len() % 4) % 4
    };
}

/// The macro, at its module's path (`crate::params::parameters!`).
pub(crate) use parameters;

#[cfg(test)]
mod tests {
    use super::*;

    crate::params::parameters! {
        /// A set for the tests.
        pub struct Sample {
            /// A stiffness.
            stiffness_pa: f64 = 10.0, unit "Pa", range Range::open_closed(0.0, 100.0),
                source "a test", short "k";
            /// A count.
            count: u32 = 3, unit "", range Range::closed(1.0, 10.0), source "a test";
            /// A switch.
            enabled: bool = true, unit "", range Range::FINITE, source "a test";
            /// An optional step.
            step_s: Option<f64> = None, unit "s", range Range::open(0.0, 1.0), source "a test";
            /// A vector.
            g: [f64; 3] = [0.0; 3], unit "-", range Range::closed(0.0, 5.0), source "a test", short "g";
        }
    }

    crate::params::parameters! {
        /// A set with a GPU twin.
        pub struct Twin {
            /// a.
            a_pa: f64 = 1.0, unit "Pa", range Range::FINITE, source "a test";
            /// b.
            b_pa: f64 = 2.0, unit "Pa", range Range::FINITE, source "a test";
            /// c.
            c_pa: f64 = 3.0, unit "Pa", range Range::FINITE, source "a test";
            /// d.
            d_pa: f64 = 4.0, unit "Pa", range Range::FINITE, source "a test";
            /// e.
            e_pa: f64 = 5.0, unit "Pa", range Range::FINITE, source "a test";
        }
        gpu TwinGpu;
    }

    #[test]
    fn ranges_say_what_they_hold() {
        let r = Range::open_closed(0.0, 1.0);
        assert!(!r.contains(0.0) && r.contains(1.0) && !r.contains(f64::NAN));
        assert_eq!(r.describe(), "in (0, 1]");
        assert_eq!(Range::closed(1e-3, 1e9).describe(), "in [0.001, 1e9]");
        assert!(Range::FINITE.contains(-1e300) && !Range::FINITE.contains(f64::INFINITY));
        for r in [
            Range::open(0.0, 1.0),
            Range::closed(-5.0, -1.0),
            Range::closed(1e-6, 1e7),
        ] {
            assert!(r.contains(r.interior()), "{r:?}");
        }
    }

    #[test]
    fn sets_read_write_and_check_by_key() {
        let mut s = Sample::default();
        assert_eq!(s.get("stiffness_pa"), Some(vec![10.0]));
        s.set("stiffness_pa", &[50.0]).unwrap();
        assert_eq!(s.stiffness_pa, 50.0);
        let e = s.set("stiffness_pa", &[0.0]).unwrap_err().to_string();
        assert!(
            e.contains("stiffness_pa = 0") && e.contains("(0, 100] Pa"),
            "{e}"
        );
        assert!(s.set("count", &[2.5]).is_err());
        s.set("count", &[4.0]).unwrap();
        assert_eq!(s.count, 4);
        s.set("step_s", &[0.5]).unwrap();
        assert_eq!(s.step_s, Some(0.5));
        assert!(s.set("g", &[1.0, 2.0]).is_err());
        assert!(s.set("g", &[1.0, 2.0, 6.0]).is_err());
        s.set("g", &[1.0, 2.0, 3.0]).unwrap();
        assert!(matches!(
            s.set("nope", &[1.0]),
            Err(ParamError::Unknown { .. })
        ));
        s.stiffness_pa = 1e3;
        assert!(s.validate().is_err());
        assert_eq!(s.spec("stiffness_pa").unwrap().short, Some("k"));
        assert_eq!(s.spec("g").unwrap().kind, Kind::Vector(3));
        assert!(s.spec("stiffness_pa").unwrap().doc.contains("A stiffness"));
    }

    #[test]
    fn tables_apply_with_the_key_named() {
        let mut s = Sample::default();
        let t: toml::Table =
            toml::from_str("stiffness_pa = 20\nenabled = false\ng = [1, 2, 3]\nstep_s = 0.25")
                .unwrap();
        apply_table("x", &t, &mut [&mut s], &[]).unwrap();
        assert_eq!(
            (s.stiffness_pa, s.enabled, s.g, s.step_s),
            (20.0, false, [1.0, 2.0, 3.0], Some(0.25))
        );
        let bad: toml::Table = toml::from_str("stiffness_pa = 200").unwrap();
        let e = apply_table("x", &bad, &mut [&mut s], &[]).unwrap_err();
        assert_eq!(e.key, "x.stiffness_pa");
        assert!(e.message.contains("200 is out of range"), "{}", e.message);
        let unknown: toml::Table = toml::from_str("stiff = 1").unwrap();
        let e = apply_table("x", &unknown, &mut [&mut s], &[]).unwrap_err();
        assert!(e.message.contains("unknown key 'stiff'") && e.message.contains("stiffness_pa"));
        let typed: toml::Table = toml::from_str("count = 1.5").unwrap();
        assert!(apply_table("x", &typed, &mut [&mut s], &[]).is_err());
    }

    #[test]
    fn the_gpu_twin_is_padded_to_sixteen_bytes() {
        assert_eq!(std::mem::size_of::<TwinGpu>(), 32);
        let g = Twin::default().gpu();
        assert_eq!((g.a_pa, g.e_pa), (1.0, 5.0));
        assert_eq!(TwinGpu::members()[4], ("e_pa", 16));
    }
}
