//! SocketCAN: real buses (`can0`) and virtual ones (`vcan0`), through the `socketcan` crate.
//!
//! Error frames are requested from the kernel and reported as [`ControllerError`]s, decoded
//! from the error class bits and data bytes of `linux/can/error.h`. Extended and remote
//! frames are skipped (nothing here speaks them); they do not end a receive early.

use std::io;
use std::time::{Duration, Instant};

use socketcan::{CanSocket, EmbeddedFrame, Frame, Socket, SocketOptions, StandardId};

use super::{BusError, CanBus, ControllerError, Received};
use crate::frame::CanFrame;

/// One SocketCAN raw socket bound to an interface.
pub struct SocketCanBus {
    name: String,
    socket: CanSocket,
}

impl SocketCanBus {
    /// Opens `interface` and asks for error frames.
    pub fn open(interface: &str) -> Result<Self, BusError> {
        let socket = CanSocket::open(interface).map_err(|e| open_error(interface, e))?;
        socket
            .set_error_filter_accept_all()
            .map_err(|e| BusError::Io {
                bus: interface.into(),
                what: "enable error frames",
                source: e,
            })?;
        Ok(Self {
            name: interface.into(),
            socket,
        })
    }
}

fn open_error(bus: &str, e: io::Error) -> BusError {
    match e.raw_os_error() {
        // ENODEV: no interface of that name.
        Some(19) => BusError::NoSuchInterface { bus: bus.into() },
        // EAFNOSUPPORT: no AF_CAN in this kernel.
        Some(97) => BusError::Unsupported { bus: bus.into() },
        _ if e.kind() == io::ErrorKind::NotFound => BusError::NoSuchInterface { bus: bus.into() },
        _ => BusError::Io {
            bus: bus.into(),
            what: "open",
            source: e,
        },
    }
}

impl CanBus for SocketCanBus {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&self, frame: &CanFrame) -> Result<(), BusError> {
        let id = StandardId::new(frame.id()).ok_or(BusError::Io {
            bus: self.name.clone(),
            what: "send",
            source: io::Error::new(io::ErrorKind::InvalidInput, "id above 0x7FF"),
        })?;
        let out = socketcan::CanFrame::new(id, frame.data()).ok_or(BusError::Io {
            bus: self.name.clone(),
            what: "send",
            source: io::Error::new(io::ErrorKind::InvalidInput, "more than 8 data bytes"),
        })?;
        self.socket
            .write_frame(&out)
            .map_err(|e| match e.raw_os_error() {
                // ENOBUFS: the interface's transmit queue is full.
                Some(105) => BusError::TxFull {
                    bus: self.name.clone(),
                },
                // ENETDOWN: the controller is bus-off or the link is down.
                Some(100) => BusError::BusOff {
                    bus: self.name.clone(),
                },
                _ => BusError::Io {
                    bus: self.name.clone(),
                    what: "send",
                    source: e,
                },
            })
    }

    fn recv(&self, timeout: Duration) -> Result<Received, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let frame = match self.socket.read_frame_timeout(left) {
                Ok(f) => f,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    return Ok(Received::Timeout);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(BusError::Io {
                        bus: self.name.clone(),
                        what: "receive",
                        source: e,
                    });
                }
            };
            match frame {
                socketcan::CanFrame::Data(d) if !d.is_extended() => {
                    let id = d.raw_id() as u16;
                    if let Ok(f) = CanFrame::new(id, d.data()) {
                        return Ok(Received::Frame(f));
                    }
                }
                socketcan::CanFrame::Error(e) => {
                    return Ok(Received::Error(controller_error(e.error_bits(), e.data())));
                }
                // Extended or remote frames: not ours; keep waiting.
                _ => {}
            }
            if Instant::now() >= deadline {
                return Ok(Received::Timeout);
            }
        }
    }
}

/// Error class bits of `linux/can/error.h` (in the error frame's id).
mod bits {
    pub const CONTROLLER: u32 = 0x004;
    pub const NO_ACK: u32 = 0x020;
    pub const BUS_OFF: u32 = 0x040;
    pub const RESTARTED: u32 = 0x100;
    /// `data[1]` of a controller problem.
    pub const RX_OVERFLOW: u8 = 0x01;
    pub const TX_OVERFLOW: u8 = 0x02;
    pub const WARNING: u8 = 0x04 | 0x08;
    pub const PASSIVE: u8 = 0x10 | 0x20;
}

/// The most severe condition an error frame reports.
pub fn controller_error(class: u32, data: &[u8]) -> ControllerError {
    let problem = data.get(1).copied().unwrap_or(0);
    if class & bits::BUS_OFF != 0 {
        ControllerError::BusOff
    } else if class & bits::RESTARTED != 0 {
        ControllerError::Restarted
    } else if class & bits::CONTROLLER != 0 && problem & bits::PASSIVE != 0 {
        ControllerError::ErrorPassive
    } else if class & bits::CONTROLLER != 0
        && problem & (bits::RX_OVERFLOW | bits::TX_OVERFLOW) != 0
    {
        ControllerError::Overrun
    } else if class & bits::CONTROLLER != 0 && problem & bits::WARNING != 0 {
        ControllerError::ErrorWarning
    } else if class & bits::NO_ACK != 0 {
        ControllerError::NoAck
    } else {
        // Transmit timeout, lost arbitration, protocol and transceiver errors.
        ControllerError::Other
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_frames_decode_to_the_worst_condition() {
        assert_eq!(controller_error(0x040, &[]), ControllerError::BusOff);
        assert_eq!(controller_error(0x044, &[0, 0x20]), ControllerError::BusOff);
        assert_eq!(
            controller_error(0x004, &[0, 0x10]),
            ControllerError::ErrorPassive
        );
        assert_eq!(
            controller_error(0x004, &[0, 0x01]),
            ControllerError::Overrun
        );
        assert_eq!(
            controller_error(0x004, &[0, 0x08]),
            ControllerError::ErrorWarning
        );
        assert_eq!(controller_error(0x020, &[]), ControllerError::NoAck);
        assert_eq!(controller_error(0x100, &[]), ControllerError::Restarted);
        assert_eq!(controller_error(0x080, &[0; 8]), ControllerError::Other);
    }

    #[test]
    fn a_missing_interface_or_kernel_support_is_a_clear_error() {
        // This kernel has no AF_CAN (Unsupported); with CAN support, the name does not exist.
        match SocketCanBus::open("nosuchcan7") {
            Err(BusError::Unsupported { bus }) | Err(BusError::NoSuchInterface { bus }) => {
                assert_eq!(bus, "nosuchcan7")
            }
            Err(e) => panic!("unexpected error: {e}"),
            Ok(_) => panic!("opened a bus that does not exist"),
        }
    }
}
