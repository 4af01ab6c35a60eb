//! Hand-written declarations of the part of libfreenect's C API the Kinect backend uses
//! (`libfreenect.h` of libfreenect 0.5, Debian `libfreenect-dev`; hardware reference §3.6).
//!
//! Only the asynchronous API: the sync wrapper (`libfreenect_sync`) waits on a condition
//! variable without a timeout, so a Kinect unplugged mid-run would hang the capture process,
//! and its thread ends silently when fakenect runs out of frames. Hand-written rather than
//! bindgen: some twenty functions and one struct of a C ABI that has been stable since 0.2,
//! and no libclang in the build.
//!
//! Linked dynamically against `libfreenect.so.0.5`, which fakenect's replacement library of
//! the same name can stand in for (`LD_LIBRARY_PATH`).

use std::ffi::{c_int, c_void};

/// `freenect_context` (opaque).
#[repr(C)]
pub struct Context {
    _private: [u8; 0],
}

/// `freenect_device` (opaque).
#[repr(C)]
pub struct Device {
    _private: [u8; 0],
}

/// `freenect_frame_mode`: 24 bytes, passed by value.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct FrameMode {
    pub reserved: u32,
    /// `freenect_resolution`.
    pub resolution: c_int,
    /// The union of `freenect_video_format` / `freenect_depth_format` (both `int`).
    pub format: i32,
    pub bytes: i32,
    pub width: i16,
    pub height: i16,
    pub data_bits_per_pixel: i8,
    pub padding_bits_per_pixel: i8,
    pub framerate: i8,
    pub is_valid: i8,
}

/// `FREENECT_RESOLUTION_MEDIUM` (640 × 480).
pub const RESOLUTION_MEDIUM: c_int = 1;
/// `FREENECT_VIDEO_RGB`: 640 × 480 × 3 bytes.
pub const VIDEO_RGB: c_int = 0;
/// `FREENECT_DEPTH_11BIT`: one u16 raw disparity per pixel, 2047 = no data.
pub const DEPTH_11BIT: c_int = 0;
/// `FREENECT_DEPTH_REGISTERED`: one u16 mm per pixel on the RGB image, 0 = no data.
pub const DEPTH_REGISTERED: c_int = 4;
/// `FREENECT_DEVICE_CAMERA` of `freenect_device_flags`.
pub const DEVICE_CAMERA: c_int = 0x02;
/// `FREENECT_LOG_WARNING` of `freenect_loglevel`.
pub const LOG_WARNING: c_int = 2;

/// `freenect_depth_cb` / `freenect_video_cb`.
pub type FrameCallback = unsafe extern "C" fn(dev: *mut Device, data: *mut c_void, timestamp: u32);

#[link(name = "freenect")]
unsafe extern "C" {
    pub fn freenect_init(ctx: *mut *mut Context, usb_ctx: *mut c_void) -> c_int;
    pub fn freenect_shutdown(ctx: *mut Context) -> c_int;
    pub fn freenect_set_log_level(ctx: *mut Context, level: c_int);
    pub fn freenect_select_subdevices(ctx: *mut Context, subdevs: c_int);
    pub fn freenect_num_devices(ctx: *mut Context) -> c_int;
    pub fn freenect_open_device(ctx: *mut Context, dev: *mut *mut Device, index: c_int) -> c_int;
    pub fn freenect_close_device(dev: *mut Device) -> c_int;
    pub fn freenect_process_events_timeout(ctx: *mut Context, timeout: *mut libc::timeval)
    -> c_int;
    pub fn freenect_set_user(dev: *mut Device, user: *mut c_void);
    pub fn freenect_get_user(dev: *mut Device) -> *mut c_void;
    pub fn freenect_set_depth_callback(dev: *mut Device, cb: Option<FrameCallback>);
    pub fn freenect_set_video_callback(dev: *mut Device, cb: Option<FrameCallback>);
    pub fn freenect_find_depth_mode(res: c_int, fmt: c_int) -> FrameMode;
    pub fn freenect_find_video_mode(res: c_int, fmt: c_int) -> FrameMode;
    pub fn freenect_set_depth_mode(dev: *mut Device, mode: FrameMode) -> c_int;
    pub fn freenect_set_video_mode(dev: *mut Device, mode: FrameMode) -> c_int;
    pub fn freenect_start_depth(dev: *mut Device) -> c_int;
    pub fn freenect_start_video(dev: *mut Device) -> c_int;
    pub fn freenect_stop_depth(dev: *mut Device) -> c_int;
    pub fn freenect_stop_video(dev: *mut Device) -> c_int;
}

#[cfg(test)]
mod tests {
    #[test]
    fn frame_mode_has_the_c_layout() {
        assert_eq!(std::mem::size_of::<super::FrameMode>(), 24);
        assert_eq!(std::mem::align_of::<super::FrameMode>(), 4);
    }
}
