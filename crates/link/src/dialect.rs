//! The generated `mavftc` dialect (messages of `dialect/mavftc.xml` plus all of common).
//! Only `link::mapping` and the framing code name these types.
#[allow(
    clippy::all,
    missing_docs,
    non_camel_case_types,
    non_snake_case,
    unused,
    deprecated
)]
mod generated {
    include!(concat!(env!("OUT_DIR"), "/dialect_module.rs"));
}
pub use generated::mavftc::*;
