//! [`param_set!`](crate::param_set): one declaration per parameter.
//!
//! Input: a struct header (attributes, name, section, the checks its `validate` runs, their
//! error type) and one entry per field: `name: type = default, "unit", [min, max], "doc";`
//! (`min`/`max` inclusive, in the field's unit; `doc` is the spec's doc line and the field's
//! doc, further `///` lines before an entry are appended to the field's doc).
//!
//! Output, all from that one list, in entry order:
//! - the struct, with `Serialize`/`Deserialize` and `deny_unknown_fields` (the caller's crate
//!   must depend on `serde`);
//! - its `Default` (the entries' defaults);
//! - `SECTION` and `SPECS: &'static [ParamSpec]`, names `section.key`;
//! - `check_ranges()`: every number of every field finite and inside its spec's range
//!   (arrays element by element in row-major order, a bool as 0/1, a named choice holds no
//!   number: see [`ParamValue`](super::ParamValue)); the first failure is a
//!   [`ParamError`](super::ParamError) naming `section.key`;
//! - `validate()`: the listed checks in order (typically `Self::check_ranges` then a
//!   hand-written `Self::rules` for the cross-field rules), each error converted with `From`.

/// Declares a parameter set; see the [module documentation](crate::params::declare).
///
/// ```
/// mavftc_core::param_set! {
///     /// Example section.
///     #[derive(Debug, Clone, Copy, PartialEq)]
///     pub struct Demo in "demo"
///         validate: [Self::check_ranges] -> mavftc_core::params::ParamError
///     {
///         gain: f64 = 2.0, "1/s", [0.0, 10.0], "a gain";
///         on: bool = true, "bool", [0, 1], "a switch";
///     }
/// }
/// assert_eq!(Demo::SPECS[0].name, "demo.gain");
/// assert!(Demo { gain: 11.0, ..Demo::default() }.validate().is_err());
/// ```
#[macro_export]
macro_rules! param_set {
    (
        $(#[$attr:meta])*
        $vis:vis struct $name:ident in $section:literal
            validate: [$($check:path),* $(,)?] -> $err:ty
        {
            $(
                $(#[$fattr:meta])*
                $field:ident : $ty:ty = $default:expr,
                    $unit:literal, [$min:expr, $max:expr], $doc:literal;
            )*
        }
    ) => {
        $(#[$attr])*
        #[derive(::serde::Serialize, ::serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        $vis struct $name {
            $(
                #[doc = $doc]
                $(#[$fattr])*
                pub $field: $ty,
            )*
        }

        impl ::core::default::Default for $name {
            fn default() -> Self {
                Self {
                    $($field: $default,)*
                }
            }
        }

        impl $name {
            /// The section of the parameter file (`[section]`).
            pub const SECTION: &'static str = $section;

            /// Every parameter of the section (`section.key`), in field order.
            pub const SPECS: &'static [$crate::params::ParamSpec] = &[
                $(
                    $crate::p!(concat!($section, ".", stringify!($field)), $unit, $min, $max, $doc),
                )*
            ];

            /// Every number finite and inside its spec's range; the first failure, in field
            /// order, names its `section.key`.
            pub fn check_ranges(&self) -> ::core::result::Result<(), $crate::params::ParamError> {
                let mut specs = Self::SPECS.iter();
                $(
                    if let Some(spec) = specs.next() {
                        $crate::params::check_range(spec, &self.$field)?;
                    }
                )*
                Ok(())
            }

            /// The section's checks, in order (see the type's documentation).
            pub fn validate(&self) -> ::core::result::Result<(), $err> {
                $($check(self)?;)*
                Ok(())
            }
        }
    };
}
