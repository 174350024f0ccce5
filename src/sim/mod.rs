//! The simulation layer: the slot-car simulator ([`env`]), the policies that drive it without
//! learning ([`policy`]), episodes and their statistics ([`rollout`]), data collection
//! ([`collect`]), calibration of a scenario ([`calibrate`]) and rendered frames ([`frames`]).

pub mod calibrate;
pub mod collect;
pub mod env;
pub mod frames;
pub mod policy;
pub mod rollout;
