//! The exact f64 physics of the model (`docs/model.md`): the single source of truth for every reported figure.

pub mod active;
pub mod amplitude;
pub mod array;
pub mod channel;
pub mod exact;
pub mod feasibility;
pub mod jammer_draws;
pub mod link;
pub mod metrics;
pub mod phasor;
pub mod propulsion;

pub use channel::{Gains, Links};
pub use exact::exact_metrics;
pub use metrics::{Design, Evaluation, Metrics};
