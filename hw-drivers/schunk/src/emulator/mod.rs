//! `autodidact-schunk-sim`'s logic: the Care-O-bot 3.9's Schunk modules answering on a bus.

pub mod axis;
