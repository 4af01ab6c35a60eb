//! The supervisor (`autodidact-supervisor`, thesis 3.1): the scheduler's state machine
//! ([`machine`], written as a table of transitions) and the view store ([`view_store`], the
//! thesis' PC-controller of 1.2.4). No IPC here; the process wiring subscribes to perception,
//! grasp and arm, turns what it sees into [`machine::Event`]s and carries out the
//! [`machine::Action`]s.

pub mod config;
pub mod machine;
pub mod observer;
pub mod view_store;
