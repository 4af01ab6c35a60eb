//! The Schunk modules of the Care-O-bot 3.9 arm (LWA 4D joints, PG70 gripper) over CAN.
//!
//! | module | job |
//! |---|---|
//! | [`probe`] | which modules answer on a bus: protocol, state, position (`autodidact can probe`) |
//! | [`frame`] | a classic CAN data frame with an 11-bit identifier, validated |
//! | [`bus`] | the bus a driver or emulator talks on: in-process, shared memory, SocketCAN |
//! | [`canopen`] | the CANopen codec (CiA 301 / 402): COB-IDs, NMT, SDO client and server, PDOs, EMCY, drive states |
//! | [`smp`] | the Schunk Motion Protocol codec: ids, fragmentation, typed requests and replies |
//! | [`emulator`] | the modules as `autodidact-schunk-sim` emulates them: axis motion, faults |
//! | [`master`] | bus masters: the CANopen master (NMT, SDO, SYNC cycle, heartbeat, EMCY, CiA 402 enable) |
//! | [`driver`] | master-side drivers of single modules: SMP requests with timeout, retries and events |
//!
//! Everything above the bus (codecs, master, emulator) is written against [`bus::CanBus`], so
//! the same code runs on a real bus, on vcan and on machines without CAN support.

pub mod bus;
pub mod canopen;
pub mod driver;
pub mod emulator;
pub mod frame;
pub mod master;
pub mod probe;
pub mod smp;
