//! The capture loop's [`CloudSink`] and [`Waiter`] on the transport layer.

use std::time::Duration;

use shared_types::clock::monotonic_ns;
use shared_types::msg::truth::TruthHeader;
use shared_types::{CloudHeader, PointXYZRGB};
use transport::{CloudPublisher, Health, LabelPublisher, Transport};

use crate::capture_loop::{CloudSink, Proceed, TruthSink, Waiter};
use crate::error::CaptureError;
use crate::source::FrameTruth;

impl CloudSink for CloudPublisher<CloudHeader> {
    fn capacity(&self) -> usize {
        CloudPublisher::capacity(self)
    }

    fn publish(
        &mut self,
        header: CloudHeader,
        points: usize,
        fill: &mut dyn FnMut(usize) -> PointXYZRGB,
    ) -> Result<u64, CaptureError> {
        let mut loan = self.loan(points)?;
        // The stage began when the frame was taken, not when the sample was loaned.
        loan.set_stage_in(header.capture_stamp_ns);
        *loan.header_mut() = header;
        Ok(self.send(loan.write_from_fn(fill))?.sequence)
    }
}

/// Sleeps on the node, so SIGINT/SIGTERM end the wait at once; feeds the process's health
/// (watchdog, `health/capture`) on every wait, and the loop waits once before every frame.
pub struct NodeWaiter<'a> {
    pub transport: &'a Transport,
    pub health: Option<&'a mut Health>,
}

impl Waiter for NodeWaiter<'_> {
    fn wait_until(&mut self, deadline_ns: u64) -> Proceed {
        if let Some(h) = self.health.as_deref_mut() {
            if let Err(e) = h.tick() {
                tracing::warn!("health/capture: {e}");
            }
            h.add_outputs(1);
        }
        let now = monotonic_ns();
        let wait = Duration::from_nanos(deadline_ns.saturating_sub(now));
        if self.transport.sleep(wait) {
            Proceed::Continue
        } else {
            Proceed::Stop
        }
    }
}

impl TruthSink for LabelPublisher {
    fn publish_truth(
        &mut self,
        cloud_sequence: u64,
        capture_stamp_ns: u64,
        width: u32,
        height: u32,
        truth: &FrameTruth,
    ) -> Result<(), CaptureError> {
        let mut header = TruthHeader::new(cloud_sequence, capture_stamp_ns, width, height);
        for object in &truth.objects {
            header.push(*object);
        }
        self.publish(header, &truth.labels)?;
        Ok(())
    }
}
