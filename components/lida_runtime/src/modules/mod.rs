//! The built-in kinds' modules, one file each: its constructor from the configs and its
//! [`crate::module::Module`] implementation over the struct of its own crate.

pub(crate) mod action_selection;
pub(crate) mod attention;
pub(crate) mod csm;
pub(crate) mod expectation;
pub(crate) mod global_workspace;
pub(crate) mod pam;
pub(crate) mod procedural_memory;
pub(crate) mod sensory_memory;
pub(crate) mod sms;
