//! A Kinect v1 opened through libfreenect's asynchronous API ([`crate::freenect_ffi`]):
//! the [`KinectDriver`] of the `kinect` feature (hardware reference §3.6).
//!
//! One context and one device per open; the depth and video callbacks copy each frame into
//! buffers owned by the device, and [`KinectDevice::grab`] runs libfreenect's event loop
//! (`freenect_process_events_timeout`, 100 ms slices) until a new depth frame has arrived
//! with a colour image beside it, or reports the device lost after the frame timeout.
//! Everything is closed again on drop, also when opening fails half way.

use std::ffi::{c_int, c_void};
use std::ptr;
use std::time::{Duration, Instant};

use shared_types::config::KinectDepthMode;

use crate::error::CaptureError;
use crate::freenect_ffi as ffi;
use crate::kinect::{DEPTH_PIXELS, KinectDevice, KinectDriver, RGB_BYTES, RawFrame};

/// Opens Kinects with the system's libfreenect (or fakenect, when it stands in for it).
#[derive(Debug, Default, Clone, Copy)]
pub struct LibfreenectDriver;

impl KinectDriver for LibfreenectDriver {
    fn open(
        &mut self,
        index: u32,
        mode: KinectDepthMode,
    ) -> Result<Box<dyn KinectDevice>, CaptureError> {
        Ok(Box::new(Freenect::open(index, mode)?))
    }

    fn name(&self) -> &str {
        "libfreenect"
    }
}

/// What the callbacks write: the newest frame of each stream.
struct Latest {
    depth: Vec<u16>,
    depth_timestamp: u32,
    depth_count: u64,
    rgb: Vec<u8>,
    rgb_count: u64,
}

struct Freenect {
    index: u32,
    ctx: *mut ffi::Context,
    dev: *mut ffi::Device,
    /// Owned (from `Box::into_raw`); libfreenect holds it as the device's user pointer.
    latest: *mut Latest,
    depth_started: bool,
    video_started: bool,
}

impl Freenect {
    fn open(index: u32, mode: KinectDepthMode) -> Result<Self, CaptureError> {
        let not_found = |detail: String| CaptureError::KinectNotFound { index, detail };
        let failed = |reason: String| CaptureError::KinectLost { index, reason };
        let mut ctx = ptr::null_mut();
        // SAFETY: out-pointer to a local; no USB context of our own.
        let rc = unsafe { ffi::freenect_init(&mut ctx, ptr::null_mut()) };
        if rc < 0 || ctx.is_null() {
            return Err(not_found(format!(
                "libfreenect could not initialise libusb (freenect_init returned {rc}): \
                 no USB access in this environment?"
            )));
        }
        let mut this = Self {
            index,
            ctx,
            dev: ptr::null_mut(),
            latest: Box::into_raw(Box::new(Latest {
                depth: vec![0; DEPTH_PIXELS],
                depth_timestamp: 0,
                depth_count: 0,
                rgb: vec![0; RGB_BYTES],
                rgb_count: 0,
            })),
            depth_started: false,
            video_started: false,
        };
        // SAFETY: `ctx` is a live context from freenect_init.
        let devices = unsafe {
            ffi::freenect_set_log_level(ctx, ffi::LOG_WARNING);
            // The cameras only: the motor and audio interfaces are not needed (and some
            // Kinect models expose no motor device at all).
            ffi::freenect_select_subdevices(ctx, ffi::DEVICE_CAMERA);
            ffi::freenect_num_devices(ctx)
        };
        if devices < 0 {
            return Err(not_found(format!(
                "listing the USB devices failed (freenect_num_devices returned {devices})"
            )));
        }
        if i64::from(index) >= i64::from(devices) {
            return Err(not_found(format!(
                "libfreenect sees {devices} Kinect{}",
                if devices == 1 { "" } else { "s" }
            )));
        }
        let mut dev = ptr::null_mut();
        // SAFETY: live context, out-pointer to a local; index < devices fits a c_int.
        let rc = unsafe { ffi::freenect_open_device(ctx, &mut dev, index as c_int) };
        if rc < 0 || dev.is_null() {
            return Err(not_found(format!(
                "freenect_open_device returned {rc}: no permission on the USB device (udev \
                 rules of libfreenect0.5), or another program holds it"
            )));
        }
        this.dev = dev;
        let format = match mode {
            KinectDepthMode::Registered => ffi::DEPTH_REGISTERED,
            KinectDepthMode::Raw11Bit => ffi::DEPTH_11BIT,
        };
        // SAFETY: plain lookups in libfreenect's mode tables.
        let (depth_mode, video_mode) = unsafe {
            (
                ffi::freenect_find_depth_mode(ffi::RESOLUTION_MEDIUM, format),
                ffi::freenect_find_video_mode(ffi::RESOLUTION_MEDIUM, ffi::VIDEO_RGB),
            )
        };
        check_mode("depth", mode.name(), &depth_mode, DEPTH_PIXELS * 2).map_err(failed)?;
        check_mode("video", "rgb", &video_mode, RGB_BYTES).map_err(failed)?;
        // SAFETY: live device; `latest` stays valid until the device is closed (Drop closes
        // the device before freeing it); the callbacks only run inside process_events.
        unsafe {
            ffi::freenect_set_user(dev, this.latest.cast::<c_void>());
            ffi::freenect_set_depth_callback(dev, Some(depth_callback));
            ffi::freenect_set_video_callback(dev, Some(video_callback));
            let rc = ffi::freenect_set_depth_mode(dev, depth_mode);
            if rc < 0 {
                return Err(failed(format!(
                    "cannot set depth mode {} (freenect_set_depth_mode returned {rc})",
                    mode.name()
                )));
            }
            let rc = ffi::freenect_set_video_mode(dev, video_mode);
            if rc < 0 {
                return Err(failed(format!(
                    "cannot set the RGB video mode (freenect_set_video_mode returned {rc})"
                )));
            }
            let rc = ffi::freenect_start_depth(dev);
            if rc < 0 {
                return Err(failed(format!(
                    "cannot start the depth stream (freenect_start_depth returned {rc})"
                )));
            }
            this.depth_started = true;
            let rc = ffi::freenect_start_video(dev);
            if rc < 0 {
                return Err(failed(format!(
                    "cannot start the video stream (freenect_start_video returned {rc})"
                )));
            }
            this.video_started = true;
        }
        Ok(this)
    }

    fn counts(&self) -> (u64, u64) {
        // SAFETY: `latest` is owned by self and only written inside process_events.
        let latest = unsafe { &*self.latest };
        (latest.depth_count, latest.rgb_count)
    }
}

/// The mode libfreenect offers must be the 640 × 480 one this backend converts.
fn check_mode(stream: &str, name: &str, mode: &ffi::FrameMode, bytes: usize) -> Result<(), String> {
    let size_ok = usize::try_from(mode.bytes).is_ok_and(|b| b == bytes);
    if mode.is_valid == 0 || mode.width != 640 || mode.height != 480 || !size_ok {
        return Err(format!(
            "libfreenect offers no 640x480 {stream} mode {name} (valid {}, {}x{}, {} bytes; \
             {bytes} expected)",
            mode.is_valid, mode.width, mode.height, mode.bytes
        ));
    }
    Ok(())
}

impl KinectDevice for Freenect {
    fn grab(&mut self, timeout: Duration, out: &mut RawFrame) -> Result<(), CaptureError> {
        let start = Instant::now();
        let (depth_before, _) = self.counts();
        loop {
            let (depth_count, rgb_count) = self.counts();
            if depth_count > depth_before && rgb_count > 0 {
                // SAFETY: as in counts(); no callback runs outside process_events.
                let latest = unsafe { &*self.latest };
                out.depth.clear();
                out.depth.extend_from_slice(&latest.depth);
                out.rgb.clear();
                out.rgb.extend_from_slice(&latest.rgb);
                out.timestamp = latest.depth_timestamp;
                return Ok(());
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(CaptureError::KinectLost {
                    index: self.index,
                    reason: format!(
                        "no {} for {:.1} s (unplugged?)",
                        if depth_count > depth_before {
                            "colour image"
                        } else {
                            "depth frame"
                        },
                        timeout.as_secs_f64()
                    ),
                });
            }
            let slice = (timeout - elapsed).min(Duration::from_millis(100));
            let mut tv = libc::timeval {
                tv_sec: slice.as_secs() as libc::time_t,
                tv_usec: libc::suseconds_t::from(slice.subsec_micros() as i32),
            };
            // SAFETY: live context; the timeval is a local.
            let rc = unsafe { ffi::freenect_process_events_timeout(self.ctx, &mut tv) };
            if rc < 0 {
                return Err(CaptureError::KinectLost {
                    index: self.index,
                    reason: format!(
                        "USB event processing failed (freenect_process_events returned {rc}): \
                         unplugged, or the end of a fakenect recording"
                    ),
                });
            }
        }
    }
}

impl Drop for Freenect {
    fn drop(&mut self) {
        // SAFETY: each pointer is live or null; the device is closed before its user data is
        // freed, and the context after its device. Return codes are ignored: a device that
        // is gone cannot be stopped, only forgotten.
        unsafe {
            if !self.dev.is_null() {
                if self.depth_started {
                    ffi::freenect_stop_depth(self.dev);
                }
                if self.video_started {
                    ffi::freenect_stop_video(self.dev);
                }
                ffi::freenect_set_depth_callback(self.dev, None);
                ffi::freenect_set_video_callback(self.dev, None);
                ffi::freenect_close_device(self.dev);
            }
            if !self.ctx.is_null() {
                ffi::freenect_shutdown(self.ctx);
            }
            drop(Box::from_raw(self.latest));
        }
    }
}

/// The device's user pointer, or `None` without one.
///
/// # Safety
/// `dev` is the device whose user pointer was set to a live `Latest` in [`Freenect::open`].
unsafe fn latest_of<'a>(dev: *mut ffi::Device) -> Option<&'a mut Latest> {
    // SAFETY: see the function's contract.
    unsafe { ffi::freenect_get_user(dev).cast::<Latest>().as_mut() }
}

/// Copies a depth frame. The buffer is read bytewise: fakenect hands over a pointer just past
/// the PGM header, which need not be aligned for u16.
unsafe extern "C" fn depth_callback(dev: *mut ffi::Device, data: *mut c_void, timestamp: u32) {
    // SAFETY: libfreenect calls this with our device and a frame of the mode set in open
    // (DEPTH_PIXELS u16 values).
    let Some(latest) = (unsafe { latest_of(dev) }) else {
        return;
    };
    if data.is_null() {
        return;
    }
    // SAFETY: see above: the frame holds 2 × DEPTH_PIXELS bytes.
    let bytes = unsafe { std::slice::from_raw_parts(data.cast::<u8>(), DEPTH_PIXELS * 2) };
    for (d, b) in latest.depth.iter_mut().zip(bytes.chunks_exact(2)) {
        *d = u16::from_ne_bytes([b[0], b[1]]);
    }
    latest.depth_timestamp = timestamp;
    latest.depth_count += 1;
}

/// Copies an RGB frame (640 × 480 × 3 bytes).
unsafe extern "C" fn video_callback(dev: *mut ffi::Device, data: *mut c_void, _timestamp: u32) {
    // SAFETY: as in depth_callback, with a frame of RGB_BYTES bytes.
    let Some(latest) = (unsafe { latest_of(dev) }) else {
        return;
    };
    if data.is_null() {
        return;
    }
    // SAFETY: see above.
    let bytes = unsafe { std::slice::from_raw_parts(data.cast::<u8>(), RGB_BYTES) };
    latest.rgb.copy_from_slice(bytes);
    latest.rgb_count += 1;
}
