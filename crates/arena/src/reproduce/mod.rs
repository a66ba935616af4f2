//! Paper reproductions. [`cao2019`]: seed 000 §5.
pub mod cao2019;
