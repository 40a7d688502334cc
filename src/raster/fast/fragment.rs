//! Per-fragment operations in GL's order (GL 4.6 §17.3): scissor (applied by clamping the
//! primitive's box), stencil test, depth test, stencil update, colour write through the mask.
//!
//! GL's rules kept here: with the depth test disabled the depth buffer is neither tested nor
//! written; a missing depth or stencil buffer makes that test pass and its writes vanish.

use crate::raster::state::RasterState;

/// Runs the stencil and depth tests for one fragment of window depth `z` and applies their
/// updates. Returns whether the fragment survives to the colour write.
#[inline(always)]
pub fn depth_stencil(
    state: &RasterState,
    front: bool,
    z: f32,
    depth: Option<&mut f32>,
    stencil: Option<&mut u8>,
) -> bool {
    let face = if front { &state.stencil_front } else { &state.stencil_back };
    let stencil = if state.stencil_test { stencil } else { None };
    if let Some(s) = stencil {
        if !face.passes(*s) {
            *s = face.update(*s, face.sfail);
            return false;
        }
        if state.depth_test
            && let Some(d) = depth
        {
            if !state.depth_func.test(z, *d) {
                *s = face.update(*s, face.dpfail);
                return false;
            }
            if state.depth_write {
                *d = z;
            }
        }
        *s = face.update(*s, face.dppass);
        return true;
    }
    if state.depth_test
        && let Some(d) = depth
    {
        if !state.depth_func.test(z, *d) {
            return false;
        }
        if state.depth_write {
            *d = z;
        }
    }
    true
}

/// Writes `c` into `dst` through glColorMask.
#[inline]
pub fn write_color(dst: &mut [f32; 4], c: [f32; 4], mask: [bool; 4]) {
    if mask == [true; 4] {
        *dst = c;
        return;
    }
    for k in 0..4 {
        if mask[k] {
            dst[k] = c[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::state::{CompareFunc, StencilFace, StencilOp};

    fn state() -> RasterState {
        RasterState::new(1, 1).with_depth(CompareFunc::Less, true).with_stencil(StencilFace {
            func: CompareFunc::Equal,
            reference: 1,
            sfail: StencilOp::Incr,
            dpfail: StencilOp::Invert,
            dppass: StencilOp::Replace,
            ..Default::default()
        })
    }

    #[test]
    fn order_stencil_then_depth_then_update() {
        let st = state();
        // Stencil fails: sfail applied, depth untouched.
        let (mut d, mut s) = (0.5f32, 0u8);
        assert!(!depth_stencil(&st, true, 0.1, Some(&mut d), Some(&mut s)));
        assert_eq!((d, s), (0.5, 1));
        // Stencil passes, depth fails: dpfail (invert), depth untouched.
        let (mut d, mut s) = (0.5f32, 1u8);
        assert!(!depth_stencil(&st, true, 0.9, Some(&mut d), Some(&mut s)));
        assert_eq!((d, s), (0.5, 254));
        // Both pass: depth written, dppass (replace with 1).
        let (mut d, mut s) = (0.5f32, 1u8);
        assert!(depth_stencil(&st, true, 0.1, Some(&mut d), Some(&mut s)));
        assert_eq!((d, s), (0.1, 1));
    }

    #[test]
    fn disabled_depth_test_neither_tests_nor_writes() {
        let mut st = RasterState::new(1, 1);
        st.depth_write = true;
        let mut d = 0.0f32;
        assert!(depth_stencil(&st, true, 0.7, Some(&mut d), None));
        assert_eq!(d, 0.0);
    }

    #[test]
    fn back_faces_use_back_state() {
        let mut st = RasterState::new(1, 1).with_stencil(StencilFace { dppass: StencilOp::Incr, ..Default::default() });
        st.stencil_back.dppass = StencilOp::Decr;
        let mut s = 5u8;
        depth_stencil(&st, false, 0.0, None, Some(&mut s));
        assert_eq!(s, 4);
        depth_stencil(&st, true, 0.0, None, Some(&mut s));
        assert_eq!(s, 5);
    }

    #[test]
    fn color_mask() {
        let mut c = [0.0; 4];
        write_color(&mut c, [1.0, 1.0, 1.0, 1.0], [true, false, true, false]);
        assert_eq!(c, [1.0, 0.0, 1.0, 0.0]);
    }
}
