//! Bus masters: the controller's side of the protocols the arm's modules speak.
//!
//! | module | job |
//! |---|---|
//! | [`canopen`] | the CANopen master (CiA 301 NMT, SDO, SYNC/PDO, heartbeat consumer, EMCY; CiA 402 enable, fault reset, quick stop) |

pub mod canopen;
