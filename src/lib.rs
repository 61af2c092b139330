//! boatsqp: trajectory planning for an autonomous motor boat in a water-current field.
//!
//! This facade re-exports the workspace crates so that the root `tests/` and
//! `benches/` (and users who want one dependency) can reach everything:
//! [`dynamics`] is the physics (`boat-dynamics`), [`sqp`] the planner (`boat-sqp`).

pub use boat_dynamics as dynamics;
pub use boat_sqp as sqp;
