//! CPU twin of `shaders/channel_gain/gains.wgsl`: `g_k[n]` and `g_j[n]` of every device and jammer
//! for all slots. The f64 reference is the model's own exact computation, so the twin is that
//! function.

pub use crate::model::exact::channel_gains;
