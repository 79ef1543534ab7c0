//! The insertion primitives: the leaves a tree uses to move the robot, and the force-based
//! insertion state detector ([`state`]).
//!
//! Every primitive works in the task's nominal hole frame H (origin at the hole's entry, z into
//! the hole) and writes the impedance set-point, stiffness, damping and feed-forward wrench of
//! the shared executor. None allocates in `tick`.
#![warn(missing_docs)]

mod approach;
mod contact;
pub mod corner_insert;
pub mod expert_insert;
mod factory;
pub mod impedance;
mod motion;
mod policy_insert;
mod push_insert;
pub mod state;
mod wiggle;

pub use approach::Approach;
pub use contact::Contact;
pub use corner_insert::CornerInsert;
pub use expert_insert::{ExpertInsert, SEARCH_AMPLITUDE, SEARCH_FREQUENCY, SEARCH_PHASE, search_wrench};
pub use factory::SkillFactory;
pub use policy_insert::PolicyInsert;
pub use push_insert::PushInsert;
pub use wiggle::Wiggle;

use std::sync::Arc;
use tacdiff_core::primitive::PrimitiveFactory;

/// All primitives of this crate, for registration.
pub fn factories() -> Vec<Arc<dyn PrimitiveFactory>> {
    vec![
        Arc::new(approach::factory()),
        Arc::new(contact::factory()),
        Arc::new(wiggle::factory()),
        Arc::new(push_insert::factory()),
        Arc::new(expert_insert::factory()),
        Arc::new(corner_insert::factory()),
        Arc::new(policy_insert::factory()),
    ]
}
