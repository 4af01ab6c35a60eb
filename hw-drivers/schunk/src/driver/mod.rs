//! Master-side drivers of single modules, written against [`crate::bus::CanBus`].
//!
//! | module | job |
//! |---|---|
//! | [`smp`] | one Schunk Motion Protocol module: requests with timeout and retries, spontaneous messages as events |

pub mod smp;
