//! The master side of one Schunk Motion Protocol module (hardware reference 1.2, 4.11).
//!
//! [`SmpModule`] sends [`Request`]s on `0x500 + id` and waits for the reply with the same
//! command code on `0x700 + id` or `0x300 + id` (both accept every kind, 1.2.5), with a
//! timeout per attempt and a number of retries (the IPA EGL driver waits up to 10 s and
//! retries; the defaults here are 10 attempts of 1 s). A negative reply `[02 cmd code]` is
//! [`SmpError::Refused`]. Everything else the module says on its own — CMD_ERROR,
//! CMD_WARNING, CMD_INFO, the impulse messages CMD_POS_REACHED / CMD_MOVE_BLOCKED, periodic
//! GET_STATE replies — and controller errors are queued as [`SmpEvent`]s for the caller to
//! drain. Frames of other modules, and commands of other masters to this one, are ignored.
//!
//! Decisions where the reference is silent:
//!
//! * Relative motions and CMD_TOGGLE_IMPULSE_MESSAGE are sent once, never retried: a lost
//!   reply does not mean a lost command, and repeating them would move twice or toggle back.
//! * Frames that arrived before a request are taken off the bus (and filed as events or
//!   dropped as stale replies) before it is sent, so a late reply to an earlier, timed-out
//!   request is not taken for the new one.
//! * A bare GET_STATE `[01 95]` is decoded as mode 0x07 (the emulator answers it so).
//! * While periodic GET_STATE is on, a state reply that does not fit the mode of a one-shot
//!   GET_STATE being waited for is a periodic one (an event); one that fits either is the
//!   answer.
//! * [`SmpModule::wait_motion`] ends on the first CMD_POS_REACHED or CMD_MOVE_BLOCKED (taken
//!   off the queue), soft-limit warning 0xD5/0xD6 or CMD_ERROR (left in the queue) received
//!   since the last motion command; CMD_STOP ends a motion without any of them (4.6).
//! * The event queue holds at most [`EVENT_CAPACITY`] events; the oldest are dropped and
//!   counted ([`SmpModule::dropped_events`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::bus::{BusError, CanBus, ControllerError, Received};
use crate::smp::{
    Code, ConfigParam, ConfigValue, DetailedError, EncodeError, Message, ModuleInfo, MovePos,
    MovePosTime, Reassembler, Reply, Request, Severity, SmpId, State, StateMode, StateRequest, cmd,
};

/// Time to wait for a reply per attempt, by default.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(1);
/// Retries after the first attempt, by default (10 attempts of 1 s: the EGL driver's 10 s).
pub const DEFAULT_RETRIES: u32 = 9;
/// Most events kept in the queue.
pub const EVENT_CAPACITY: usize = 1024;

/// Something the module said on its own, or the bus reported (1.2.5, 1.2.7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SmpEvent {
    /// CMD_ERROR `[02 88 code]`: the module has an error pending until CMD_ACK.
    Error(Code),
    /// CMD_WARNING `[02 89 code]`.
    Warning(Code),
    /// CMD_INFO `[02 8A code]` (INFO_BOOT after a reboot, framing complaints).
    Info(Code),
    /// Impulse CMD_POS_REACHED `[05 94 pos]`, in the module's units.
    PositionReached(f32),
    /// Impulse CMD_MOVE_BLOCKED `[05 93 pos]`.
    MoveBlocked(f32),
    /// A periodic GET_STATE reply (GET_STATE with `time > 0`).
    State(State),
    /// The CAN controller reported an error.
    Controller(ControllerError),
}

/// How a motion ended ([`SmpModule::wait_motion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionEnd {
    /// CMD_POS_REACHED at this position.
    Reached(f32),
    /// CMD_MOVE_BLOCKED at this position (after MOVE_VEL on a gripper: an object is held).
    Blocked(f32),
    /// A soft limit stopped a velocity motion: CMD_WARNING 0xD5 or 0xD6.
    SoftLimit(Code),
}

/// Why a request to an SMP module failed.
#[derive(Debug, thiserror::Error)]
pub enum SmpError {
    /// No (matching) answer in time.
    #[error(
        "SMP module {module}: no answer to {what} within {attempts} attempt(s) of {per_attempt:?}"
    )]
    Timeout {
        /// The module id.
        module: u8,
        /// What was asked for (the command, or the end of a motion).
        what: String,
        /// How many times the request was sent.
        attempts: u32,
        /// How long each attempt waited.
        per_attempt: Duration,
    },
    /// The module answered `[02 cmd code]` (1.2.5).
    #[error("SMP module {module}: {} refused with {code}", cmd::Label(*command))]
    Refused {
        /// The module id.
        module: u8,
        /// The refused command.
        command: u8,
        /// Why (its [`Code::name`] is in the message).
        code: Code,
    },
    /// The module reported an error (CMD_ERROR) while a motion was waited for.
    #[error("SMP module {module}: reported error {code} during the motion (clear it with CMD_ACK)")]
    Fault {
        /// The module id.
        module: u8,
        /// The error.
        code: Code,
    },
    /// The reply did not decode, or is not what the command is answered with.
    #[error("SMP module {module}: {}: {reason}", cmd::Label(*command))]
    Protocol {
        /// The module id.
        module: u8,
        /// The command whose reply was wrong.
        command: u8,
        /// What was wrong.
        reason: String,
    },
    /// The request cannot be put into frames.
    #[error("SMP module {module}: cannot send {}: {source}", cmd::Label(*command))]
    Encode {
        /// The module id.
        module: u8,
        /// The command.
        command: u8,
        /// Why.
        #[source]
        source: EncodeError,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

impl SmpError {
    /// The module's code for refusals and faults.
    pub fn code(&self) -> Option<Code> {
        match self {
            SmpError::Refused { code, .. } | SmpError::Fault { code, .. } => Some(*code),
            _ => None,
        }
    }
}

enum Step {
    Message(Message),
    Other,
    Timeout,
}

/// The master's handle on one SMP module on a bus (hardware reference 1.2, 4.11).
pub struct SmpModule<'a> {
    bus: &'a dyn CanBus,
    id: u8,
    timeout: Duration,
    retries: u32,
    reassembler: Reassembler,
    events: VecDeque<(u64, SmpEvent)>,
    seq: u64,
    motion_seq: u64,
    periodic: Option<StateMode>,
    dropped_events: u64,
}

impl<'a> SmpModule<'a> {
    /// Module `id` on `bus`, with [`DEFAULT_TIMEOUT`] and [`DEFAULT_RETRIES`].
    pub fn new(bus: &'a dyn CanBus, id: u8) -> Self {
        Self {
            bus,
            id,
            timeout: DEFAULT_TIMEOUT,
            retries: DEFAULT_RETRIES,
            reassembler: Reassembler::new(),
            events: VecDeque::new(),
            seq: 0,
            motion_seq: 0,
            periodic: None,
            dropped_events: 0,
        }
    }

    /// How long each attempt waits for the reply.
    #[must_use]
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// How often a request is repeated after the first attempt timed out.
    #[must_use]
    pub fn with_retries(mut self, retries: u32) -> Self {
        self.retries = retries;
        self
    }

    /// The module id.
    pub fn id(&self) -> u8 {
        self.id
    }

    /// Sends `request` and returns the module's positive reply (1.2.5, 1.2.6): the reply
    /// with the same command code; `[02 cmd code]` is [`SmpError::Refused`]. Retries after
    /// each timeout, except for relative motions and CMD_TOGGLE_IMPULSE_MESSAGE.
    pub fn request(&mut self, request: &Request) -> Result<Reply, SmpError> {
        let command = request.command();
        let frames = request
            .to_frames(self.id)
            .map_err(|source| SmpError::Encode {
                module: self.id,
                command,
                source,
            })?;
        let mode = match request {
            Request::GetState(None) => StateMode::ALL,
            r => r.state_mode().unwrap_or(StateMode::ALL),
        };
        self.absorb()?;
        if is_motion(request) {
            self.motion_seq = self.seq;
        }
        let attempts = if retryable(request) {
            self.retries.saturating_add(1)
        } else {
            1
        };
        for attempt in 1..=attempts {
            for f in &frames {
                self.bus.send(f)?;
            }
            let deadline = Instant::now() + self.timeout;
            loop {
                match self.step(deadline)? {
                    Step::Message(m) => {
                        if let Some(result) = self.match_reply(command, mode, &m) {
                            if result.is_ok()
                                && let Request::GetState(Some(s)) = request
                            {
                                self.periodic = (s.period > 0.0).then_some(s.mode);
                            }
                            return result;
                        }
                        self.file(&m);
                    }
                    Step::Other => {}
                    Step::Timeout => break,
                }
                if Instant::now() >= deadline {
                    break;
                }
            }
            if attempt < attempts {
                tracing::debug!(
                    "SMP module {}: no answer to {} (attempt {attempt} of {attempts}), retrying",
                    self.id,
                    cmd::Label(command)
                );
            }
        }
        Err(SmpError::Timeout {
            module: self.id,
            what: cmd::Label(command).to_string(),
            attempts,
            per_attempt: self.timeout,
        })
    }

    // ----- convenience -----

    /// CMD_REFERENCE (0x92): starts homing; [`wait_motion`](Self::wait_motion) for its end.
    pub fn reference(&mut self) -> Result<(), SmpError> {
        self.expect_ok(Request::Reference)
    }

    /// MOVE_POS (0xB0) to `position` (module units) with the stored targets: the estimated
    /// duration in s, `None` if the module gave none.
    pub fn move_pos(&mut self, position: f32) -> Result<Option<f32>, SmpError> {
        self.move_pos_with(MovePos::to(position))
    }

    /// MOVE_POS (0xB0) with optional velocity, acceleration, current, jerk.
    pub fn move_pos_with(&mut self, m: MovePos) -> Result<Option<f32>, SmpError> {
        self.expect_time(Request::MovePos(m))
    }

    /// MOVE_POS_REL (0xB8) by `distance`: the estimated duration. Sent once (not retried).
    pub fn move_pos_rel(&mut self, distance: f32) -> Result<Option<f32>, SmpError> {
        self.expect_time(Request::MovePosRel(MovePos::to(distance)))
    }

    /// MOVE_POS_TIME (0xB1): the duration the module will take.
    pub fn move_pos_time(&mut self, m: MovePosTime) -> Result<Option<f32>, SmpError> {
        self.expect_time(Request::MovePosTime(m))
    }

    /// MOVE_VEL (0xB5) at `velocity` (signed, module units per s).
    pub fn move_vel(&mut self, velocity: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::MoveVel {
            velocity,
            current: None,
        })
    }

    /// MOVE_VEL (0xB5) with a current limit (A).
    pub fn move_vel_current(&mut self, velocity: f32, current: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::MoveVel {
            velocity,
            current: Some(current),
        })
    }

    /// CMD_STOP (0x91): controlled stop.
    pub fn stop(&mut self) -> Result<(), SmpError> {
        self.expect_ok(Request::Stop)
    }

    /// CMD_EMERGENCY_STOP (0x90): the module stops at once and reports 0xD9 until CMD_ACK.
    pub fn emergency_stop(&mut self) -> Result<(), SmpError> {
        self.expect_ok(Request::EmergencyStop)
    }

    /// CMD_ACK (0x8B): clears the pending error.
    pub fn ack(&mut self) -> Result<(), SmpError> {
        self.expect_ok(Request::Ack)
    }

    /// CMD_REBOOT (0xE0); the module then sends CMD_INFO INFO_BOOT (an event).
    pub fn reboot(&mut self) -> Result<(), SmpError> {
        self.expect_ok(Request::Reboot)
    }

    /// GET_STATE (0x95) once, with the fields of `mode` (1.2.7). Also ends periodic mode.
    pub fn get_state(&mut self, mode: StateMode) -> Result<State, SmpError> {
        self.get_state_periodic(0.0, mode)
    }

    /// GET_STATE with `period` s: the first reply; the module then sends one every `period`
    /// s, queued as [`SmpEvent::State`], until a GET_STATE with period 0.
    pub fn get_state_periodic(&mut self, period: f32, mode: StateMode) -> Result<State, SmpError> {
        let req = Request::GetState(Some(StateRequest { period, mode }));
        match self.request(&req)? {
            Reply::State(s) => Ok(s),
            other => Err(self.unexpected(cmd::GET_STATE, &other)),
        }
    }

    /// GET_CONFIG (0x80) of one sub-parameter (1.2.8).
    pub fn get_config(&mut self, param: ConfigParam) -> Result<ConfigValue, SmpError> {
        match self.request(&Request::GetConfig(Some(param)))? {
            Reply::Config(v) if v.param() == param => Ok(v),
            other => Err(self.unexpected(cmd::GET_CONFIG, &other)),
        }
    }

    /// GET_CONFIG (0x80) without sub-parameter: the module info.
    pub fn module_info(&mut self) -> Result<ModuleInfo, SmpError> {
        match self.request(&Request::GetConfig(None))? {
            Reply::ModuleInfo(i) => Ok(i),
            other => Err(self.unexpected(cmd::GET_CONFIG, &other)),
        }
    }

    /// SET_CONFIG (0x81).
    pub fn set_config(&mut self, value: ConfigValue) -> Result<(), SmpError> {
        let param = value.param();
        match self.request(&Request::SetConfig(value))? {
            Reply::ConfigSet(p) if p == param => Ok(()),
            other => Err(self.unexpected(cmd::SET_CONFIG, &other)),
        }
    }

    /// SET_TARGET_VEL (0xA0), module units per s.
    pub fn set_target_vel(&mut self, velocity: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::SetTargetVel(velocity))
    }

    /// SET_TARGET_ACC (0xA1), module units per s².
    pub fn set_target_acc(&mut self, acceleration: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::SetTargetAcc(acceleration))
    }

    /// SET_TARGET_JERK (0xA2).
    pub fn set_target_jerk(&mut self, jerk: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::SetTargetJerk(jerk))
    }

    /// SET_TARGET_CUR (0xA3), A.
    pub fn set_target_cur(&mut self, current: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::SetTargetCur(current))
    }

    /// SET_TARGET_TIME (0xA4), s.
    pub fn set_target_time(&mut self, time: f32) -> Result<(), SmpError> {
        self.expect_ok(Request::SetTargetTime(time))
    }

    /// GET_DETAILED_ERROR_INFO (0x96): `None` when the module has nothing to report
    /// (`[02 96 05]` INFO_FAILED).
    pub fn detailed_error(&mut self) -> Result<Option<DetailedError>, SmpError> {
        match self.request(&Request::GetDetailedErrorInfo) {
            Ok(Reply::DetailedError(d)) => Ok(Some(d)),
            Ok(other) => Err(self.unexpected(cmd::GET_DETAILED_ERROR_INFO, &other)),
            Err(SmpError::Refused {
                code: Code::INFO_FAILED,
                ..
            }) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// CMD_TOGGLE_IMPULSE_MESSAGE (0xE7): whether impulse messages are now on. Sent once.
    pub fn toggle_impulse_messages(&mut self) -> Result<bool, SmpError> {
        match self.request(&Request::ToggleImpulseMessage)? {
            Reply::ImpulseMessages(on) => Ok(on),
            other => Err(self.unexpected(cmd::CMD_TOGGLE_IMPULSE_MESSAGE, &other)),
        }
    }

    /// Waits up to `timeout` for the end of the motion started by the last motion command
    /// (reference, MOVE_POS*, MOVE_VEL): CMD_POS_REACHED, CMD_MOVE_BLOCKED or a soft-limit
    /// warning; a CMD_ERROR is [`SmpError::Fault`] (1.2.5, 4.7).
    pub fn wait_motion(&mut self, timeout: Duration) -> Result<MotionEnd, SmpError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(end) = self.take_motion_end() {
                return end;
            }
            if let Step::Message(m) = self.step(deadline)? {
                self.file(&m);
            }
            if Instant::now() >= deadline {
                return self.take_motion_end().unwrap_or(Err(SmpError::Timeout {
                    module: self.id,
                    what: "the end of the motion (CMD_POS_REACHED or CMD_MOVE_BLOCKED)".into(),
                    attempts: 1,
                    per_attempt: timeout,
                }));
            }
        }
    }

    // ----- events -----

    /// Receives for `duration`, queueing what the module sends.
    pub fn poll(&mut self, duration: Duration) -> Result<(), SmpError> {
        let deadline = Instant::now() + duration;
        loop {
            if let Step::Message(m) = self.step(deadline)? {
                self.file(&m);
            }
            if Instant::now() >= deadline {
                return Ok(());
            }
        }
    }

    /// The oldest queued event, waiting up to `timeout` for one.
    pub fn next_event(&mut self, timeout: Duration) -> Result<Option<SmpEvent>, SmpError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some((_, e)) = self.events.pop_front() {
                return Ok(Some(e));
            }
            if let Step::Message(m) = self.step(deadline)? {
                self.file(&m);
            }
            if self.events.is_empty() && Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }

    /// All queued events, oldest first (without receiving).
    pub fn drain_events(&mut self) -> Vec<SmpEvent> {
        self.events.drain(..).map(|(_, e)| e).collect()
    }

    /// Events dropped because the queue was full.
    pub fn dropped_events(&self) -> u64 {
        self.dropped_events
    }

    // ----- internals -----

    fn expect_ok(&mut self, request: Request) -> Result<(), SmpError> {
        match self.request(&request)? {
            Reply::Ok(_) => Ok(()),
            other => Err(self.unexpected(request.command(), &other)),
        }
    }

    fn expect_time(&mut self, request: Request) -> Result<Option<f32>, SmpError> {
        match self.request(&request)? {
            Reply::MoveTime { seconds, .. } => Ok(Some(seconds)),
            Reply::Ok(_) => Ok(None),
            other => Err(self.unexpected(request.command(), &other)),
        }
    }

    fn unexpected(&self, command: u8, reply: &Reply) -> SmpError {
        SmpError::Protocol {
            module: self.id,
            command,
            reason: format!("unexpected reply {reply:?}"),
        }
    }

    /// One receive until `deadline`: a complete message from this module, something else
    /// (filed or ignored), or nothing in time.
    fn step(&mut self, deadline: Instant) -> Result<Step, SmpError> {
        let left = deadline.saturating_duration_since(Instant::now());
        Ok(match self.bus.recv(left)? {
            Received::Timeout => Step::Timeout,
            Received::Error(e) => {
                self.push_event(SmpEvent::Controller(e));
                Step::Other
            }
            Received::Frame(f) => {
                let ours = SmpId::from_can_id(f.id())
                    .is_some_and(|id| id.module == self.id && id.channel.from_module());
                if !ours {
                    return Ok(Step::Other);
                }
                match self.reassembler.push(&f) {
                    Ok(Some(m)) => Step::Message(m),
                    Ok(None) => Step::Other,
                    Err(e) => {
                        tracing::debug!("SMP module {}: dropping a frame: {e}", self.id);
                        Step::Other
                    }
                }
            }
        })
    }

    /// Takes what already arrived off the bus (at most a few hundred frames).
    fn absorb(&mut self) -> Result<(), SmpError> {
        for _ in 0..512 {
            match self.step(Instant::now())? {
                Step::Message(m) => self.file(&m),
                Step::Other => {}
                Step::Timeout => break,
            }
        }
        Ok(())
    }

    /// The answer to `command` if `m` is it.
    fn match_reply(
        &self,
        command: u8,
        mode: StateMode,
        m: &Message,
    ) -> Option<Result<Reply, SmpError>> {
        if m.command() != command {
            return None;
        }
        match Reply::decode(m.bytes(), mode) {
            Ok(Reply::Refused { command, code }) => Some(Err(SmpError::Refused {
                module: self.id,
                command,
                code,
            })),
            Ok(Reply::Spontaneous { .. } | Reply::PositionReached(_) | Reply::MoveBlocked(_)) => {
                None
            }
            Ok(r) => Some(Ok(r)),
            Err(e) => {
                if command == cmd::GET_STATE
                    && let Some(p) = self.periodic
                    && Reply::decode(m.bytes(), p).is_ok()
                {
                    return None;
                }
                Some(Err(SmpError::Protocol {
                    module: self.id,
                    command,
                    reason: format!("undecodable reply {:02X?}: {e}", m.bytes()),
                }))
            }
        }
    }

    /// A message that answers nothing being waited for: an event, or a stale reply.
    fn file(&mut self, m: &Message) {
        let mode = self.periodic.unwrap_or(StateMode::ALL);
        let event = match Reply::decode(m.bytes(), mode) {
            Ok(Reply::Spontaneous { severity, code }) => Some(match severity {
                Severity::Error => SmpEvent::Error(code),
                Severity::Warning => SmpEvent::Warning(code),
                Severity::Info => SmpEvent::Info(code),
            }),
            Ok(Reply::PositionReached(p)) => Some(SmpEvent::PositionReached(p)),
            Ok(Reply::MoveBlocked(p)) => Some(SmpEvent::MoveBlocked(p)),
            Ok(Reply::State(s)) if self.periodic.is_some() => Some(SmpEvent::State(s)),
            Ok(other) => {
                tracing::debug!("SMP module {}: stale reply {other:?}", self.id);
                None
            }
            Err(e) => {
                tracing::debug!("SMP module {}: undecodable message {m:?}: {e}", self.id);
                None
            }
        };
        if let Some(e) = event {
            self.push_event(e);
        }
    }

    fn push_event(&mut self, e: SmpEvent) {
        if self.events.len() >= EVENT_CAPACITY {
            self.events.pop_front();
            self.dropped_events += 1;
        }
        self.events.push_back((self.seq, e));
        self.seq += 1;
    }

    /// The first motion-ending event since the last motion command.
    fn take_motion_end(&mut self) -> Option<Result<MotionEnd, SmpError>> {
        let since = self.motion_seq;
        let index = self.events.iter().position(|(seq, e)| {
            *seq >= since
                && matches!(
                    e,
                    SmpEvent::PositionReached(_)
                        | SmpEvent::MoveBlocked(_)
                        | SmpEvent::Error(_)
                        | SmpEvent::Warning(Code::ERROR_SOFT_LOW | Code::ERROR_SOFT_HIGH)
                )
        })?;
        let event = self.events[index].1;
        let result = match event {
            SmpEvent::PositionReached(p) => Ok(MotionEnd::Reached(p)),
            SmpEvent::MoveBlocked(p) => Ok(MotionEnd::Blocked(p)),
            SmpEvent::Warning(code) => Ok(MotionEnd::SoftLimit(code)),
            SmpEvent::Error(code) => Err(SmpError::Fault {
                module: self.id,
                code,
            }),
            // Not selected above.
            SmpEvent::Info(_) | SmpEvent::State(_) | SmpEvent::Controller(_) => return None,
        };
        if matches!(
            event,
            SmpEvent::PositionReached(_) | SmpEvent::MoveBlocked(_)
        ) {
            self.events.remove(index);
        }
        // Each motion ends once.
        self.motion_seq = self.seq;
        Some(result)
    }
}

/// Commands that start a motion (whose end [`SmpModule::wait_motion`] waits for).
fn is_motion(r: &Request) -> bool {
    matches!(
        r,
        Request::Reference
            | Request::MovePos(_)
            | Request::MovePosTime(_)
            | Request::MovePosRel(_)
            | Request::MovePosTimeRel(_)
            | Request::MoveVel { .. }
    )
}

/// Whether sending `r` twice does no more than sending it once.
fn retryable(r: &Request) -> bool {
    !matches!(
        r,
        Request::MovePosRel(_) | Request::MovePosTimeRel(_) | Request::ToggleImpulseMessage
    )
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::thread::JoinHandle;

    use super::*;
    use crate::bus::memory::{MemoryBus, MemoryEndpoint};
    use crate::frame::CanFrame;

    fn f(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::new(id, data).unwrap()
    }

    /// A scripted module: answers every frame it receives with `script(frame)`.
    struct Responder {
        stop: Arc<AtomicBool>,
        thread: Option<JoinHandle<usize>>,
    }

    impl Responder {
        fn start(
            endpoint: MemoryEndpoint,
            script: impl Fn(&CanFrame) -> Vec<CanFrame> + Send + 'static,
        ) -> Self {
            let stop = Arc::new(AtomicBool::new(false));
            let s = Arc::clone(&stop);
            let thread = std::thread::spawn(move || {
                let mut received = 0;
                while !s.load(Ordering::Relaxed) {
                    if let Ok(Received::Frame(fr)) = endpoint.recv(Duration::from_millis(20)) {
                        received += 1;
                        for out in script(&fr) {
                            let _ = endpoint.send(&out);
                        }
                    }
                }
                received
            });
            Self {
                stop,
                thread: Some(thread),
            }
        }

        /// Stops it; how many frames it received.
        fn finish(mut self) -> usize {
            self.stop.store(true, Ordering::Relaxed);
            self.thread.take().map(|t| t.join().unwrap()).unwrap_or(0)
        }
    }

    impl Drop for Responder {
        fn drop(&mut self) {
            self.stop.store(true, Ordering::Relaxed);
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }

    #[test]
    fn a_timeout_says_what_was_asked_and_relative_moves_are_not_retried() {
        let bus = MemoryBus::new("mem");
        let (me, silent) = (bus.endpoint(), bus.endpoint());
        let silent = Responder::start(silent, |_| Vec::new());
        let mut m = SmpModule::new(&me, 12)
            .with_timeout(Duration::from_millis(50))
            .with_retries(2);
        let e = m.get_state(StateMode::ALL).unwrap_err();
        assert!(matches!(e, SmpError::Timeout { attempts: 3, .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "SMP module 12: no answer to 0x95 GET_STATE within 3 attempt(s) of 50ms"
        );
        let e = m.move_pos_rel(1.0).unwrap_err();
        assert!(matches!(e, SmpError::Timeout { attempts: 1, .. }), "{e:?}");
        let e = m.wait_motion(Duration::from_millis(50)).unwrap_err();
        assert!(e.to_string().contains("the end of the motion"), "{e}");
        assert_eq!(silent.finish(), 4);
    }

    #[test]
    fn other_ids_stale_replies_and_spontaneous_messages_do_not_confuse() {
        let bus = MemoryBus::new("mem");
        let (me, module) = (bus.endpoint(), bus.endpoint());
        let responder = Responder::start(module, |fr| {
            if fr.id() != 0x50C {
                return Vec::new();
            }
            vec![
                // Another module's answer to the same command.
                f(0x70B, &[0x03, 0x91, 0x4F, 0x4B]),
                // Another master's command to this module.
                f(0x50C, &[0x01, 0x91]),
                // An error, a garbled frame, an impulse, an unrelated reply, then the answer.
                f(0x30C, &[0x02, 0x88, 0x71]),
                f(0x70C, &[0x05, 0x86, 1]),
                f(0x70C, &[0x05, 0x94, 0x00, 0x00, 0x20, 0x41]),
                f(0x70C, &[0x03, 0x8B, 0x4F, 0x4B]),
                f(0x70C, &[0x03, 0x91, 0x4F, 0x4B]),
            ]
        });
        let mut m = SmpModule::new(&me, 12).with_timeout(Duration::from_secs(2));
        m.stop().unwrap();
        assert_eq!(
            m.drain_events(),
            [
                SmpEvent::Error(Code::ERROR_TEMP_HIGH),
                SmpEvent::PositionReached(10.0)
            ]
        );
        drop(responder);
    }

    #[test]
    fn refusals_and_garbled_replies_are_typed() {
        let bus = MemoryBus::new("mem");
        let (me, module) = (bus.endpoint(), bus.endpoint());
        let _responder = Responder::start(module, |fr| match fr.data() {
            [0x06, 0x95, ..] => vec![f(0x70C, &[0x03, 0x95, 0x01, 0x02])],
            [0x05, 0xB0, ..] => vec![f(0x70C, &[0x02, 0xB0, 0x1B])],
            [0x01, 0x92] => vec![f(0x70C, &[0x03, 0x92, 0x4E, 0x4F])],
            [0x01, 0x96] => vec![f(0x70C, &[0x02, 0x96, 0x05])],
            _ => Vec::new(),
        });
        let mut m = SmpModule::new(&me, 12).with_timeout(Duration::from_secs(2));
        let e = m.move_pos(70.0).unwrap_err();
        assert_eq!(e.code(), Some(Code::INFO_VALUE_LIMIT_MAX));
        assert_eq!(
            e.to_string(),
            "SMP module 12: 0xB0 MOVE_POS refused with 0x1B INFO_VALUE_LIMIT_MAX"
        );
        let e = m.get_state(StateMode::ALL).unwrap_err();
        assert!(
            matches!(e, SmpError::Protocol { command: 0x95, .. }),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with("SMP module 12: 0x95 GET_STATE: undecodable reply")
        );
        let e = m.reference().unwrap_err();
        assert!(e.to_string().contains("expected the text \"OK\""), "{e}");
        assert_eq!(m.detailed_error().unwrap(), None);
        // A request that cannot be encoded.
        let e = m
            .request(&Request::Unknown {
                command: 0x85,
                params: vec![],
            })
            .unwrap_err();
        assert!(matches!(e, SmpError::Encode { .. }), "{e:?}");
    }
}
