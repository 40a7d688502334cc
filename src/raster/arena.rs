//! The memory a draw's triangle records live in: one zeroed array for the whole draw, which
//! the kernel may back with 2 MiB pages (Linux's transparent huge pages, asked for with
//! `madvise(MADV_HUGEPAGE)` before the array is first touched).
//!
//! Why: a tile reads its records in submission order, and each one is somewhere in the
//! draw's megabytes of records (thousands of 4 KiB pages for a draw of 100K small
//! triangles), so with small pages nearly every record read misses the TLB and waits on a
//! page walk. In 2 MiB pages the whole array is a dozen TLB entries. Nothing here changes a value: only where the
//! bytes are, and how fast they are found.
//!
//! Elsewhere (another OS, or a kernel with transparent huge pages off) the array is plain
//! zeroed memory. A framebuffer's attachments are advised the same way (`filled_vec`,
//! `zeroed_vec`).

use std::ptr::NonNull;

/// Types for which every byte zero is a valid value (plain integers and floats, and arrays and
/// `repr(C)` structs of them), so that a fresh array of zero pages holds valid elements.
///
/// # Safety
/// An all-zero bit pattern must be a valid `Self`.
pub(crate) unsafe trait Zeroable: Copy {}

/// A fixed-length array of `T` in its own anonymous mapping, zeroed, aligned to 2 MiB when at
/// least that large (see the module comment). Dereferences to `[T]`.
pub(crate) struct HugeArray<T: Zeroable> {
    ptr: NonNull<T>,
    len: usize,
    /// The mapping's length (0 for an empty array, which maps nothing).
    mapped: usize,
}

// SAFETY: a `HugeArray` owns its elements as a `Box<[T]>` does.
unsafe impl<T: Zeroable + Send> Send for HugeArray<T> {}
// SAFETY: as `Box<[T]>`: shared references give only `&[T]`.
unsafe impl<T: Zeroable + Sync> Sync for HugeArray<T> {}

/// The huge page size asked for.
const HUGE: usize = 2 << 20;

impl<T: Zeroable> HugeArray<T> {
    /// `len` zeroed elements (none mapped for `len == 0`). Aborts as `Vec` does when the
    /// memory cannot be had.
    pub fn zeroed(len: usize) -> HugeArray<T> {
        let bytes = len.checked_mul(std::mem::size_of::<T>()).expect("a record arena's size overflows usize");
        if bytes == 0 {
            return HugeArray { ptr: NonNull::dangling(), len, mapped: 0 };
        }
        let (ptr, mapped) = map_zeroed(bytes, std::mem::align_of::<T>());
        HugeArray { ptr: ptr.cast(), len, mapped }
    }
}

impl<T: Zeroable> std::ops::Deref for HugeArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `ptr` holds `len` initialised elements (zero is a valid `T`), or is dangling
        // and aligned with `len` of zero-sized elements or none.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Zeroable> std::ops::DerefMut for HugeArray<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as `deref`, and `&mut self` is the only access.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Zeroable> Drop for HugeArray<T> {
    fn drop(&mut self) {
        if self.mapped != 0 {
            // SAFETY: `ptr` and `mapped` are what `map_zeroed` returned, released once.
            unsafe { unmap(self.ptr.cast(), self.mapped) };
        }
    }
}

/// `n` copies of `value` in a vector whose storage the kernel may back with huge pages: the
/// 2 MiB-aligned part of it advised before it is first written (a framebuffer's attachments,
/// whose tiles are walked, and their next tile prefetched, a page at a time). Best effort:
/// storage the allocator hands back from earlier use keeps the pages it has.
pub(crate) fn filled_vec<T: Copy>(n: usize, value: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise_huge(v.as_ptr() as usize, n * std::mem::size_of::<T>());
    v.resize(n, value);
    v
}

/// `filled_vec` of zeros, allocated zeroed: fresh memory that size comes from the OS as zero
/// pages nothing has touched yet, so they are advised in time and written only when a tile is
/// (writing the zeros, as `filled_vec` does, would touch every page at once).
pub(crate) fn zeroed_vec<T: Zeroable>(n: usize) -> Vec<T> {
    // SAFETY: zero bytes are a valid `T` (`Zeroable`).
    let zero: T = unsafe { std::mem::zeroed() };
    let v = vec![zero; n];
    advise_huge(v.as_ptr() as usize, n * std::mem::size_of::<T>());
    v
}

/// Advises the 2 MiB-aligned part of the `bytes` from `p` for huge pages (Linux; a hint that
/// changes no byte, and nothing elsewhere).
fn advise_huge(p: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        let (start, end) = (p.next_multiple_of(HUGE), (p + bytes) / HUGE * HUGE);
        if end > start {
            // SAFETY: [start, end) lies inside the caller's allocation; the advice changes no
            // byte of it.
            unsafe { libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE) };
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes);
}

// SAFETY: integers and floats, and arrays of them, for which zero bytes are 0 and 0.0.
unsafe impl Zeroable for u8 {}
// SAFETY: as above.
unsafe impl Zeroable for [f32; 4] {}

/// `bytes` (> 0) of zeroed memory aligned to `align`, and the length to give back to `unmap`:
/// on Linux a private anonymous mapping, trimmed to 2 MiB boundaries and advised for huge
/// pages when it is at least that large.
#[cfg(target_os = "linux")]
fn map_zeroed(bytes: usize, align: usize) -> (NonNull<u8>, usize) {
    let page = 4096;
    assert!(align <= page, "a mapping is page-aligned");
    let huge = bytes >= HUGE;
    let round = if huge { HUGE } else { page };
    let len = bytes.checked_next_multiple_of(round).expect("a record arena's size overflows usize");
    // Room to move the start up to the next 2 MiB boundary.
    let extra = if huge { HUGE } else { 0 };
    // SAFETY: a new private anonymous mapping; nothing else refers to it.
    let raw = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            len + extra,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if raw == libc::MAP_FAILED {
        std::alloc::handle_alloc_error(std::alloc::Layout::from_size_align(bytes, align).expect("a valid layout"));
    }
    let raw = raw as usize;
    let start = if huge { raw.next_multiple_of(HUGE) } else { raw };
    // SAFETY: the parts of the new mapping before `start` and after `start + len`, which
    // nothing refers to.
    unsafe {
        if start > raw {
            libc::munmap(raw as *mut libc::c_void, start - raw);
        }
        let end = start + len;
        if raw + len + extra > end {
            libc::munmap(end as *mut libc::c_void, raw + len + extra - end);
        }
    }
    // (Its failure, on a kernel without transparent huge pages, leaves small pages.)
    advise_huge(start, len);
    (NonNull::new(start as *mut u8).expect("mmap gives a non-null address"), len)
}

/// # Safety
/// `ptr` and `len` are a `map_zeroed`'s, not yet given back.
#[cfg(target_os = "linux")]
unsafe fn unmap(ptr: NonNull<u8>, len: usize) {
    // SAFETY: the caller's.
    unsafe { libc::munmap(ptr.as_ptr() as *mut libc::c_void, len) };
}

/// Elsewhere: zeroed memory from the global allocator, aligned to a cache line.
#[cfg(not(target_os = "linux"))]
fn map_zeroed(bytes: usize, align: usize) -> (NonNull<u8>, usize) {
    assert!(align <= 64, "arena elements are aligned to at most a cache line");
    let layout = std::alloc::Layout::from_size_align(bytes, 64).expect("a valid layout");
    // SAFETY: `bytes` > 0.
    let p = unsafe { std::alloc::alloc_zeroed(layout) };
    (NonNull::new(p).unwrap_or_else(|| std::alloc::handle_alloc_error(layout)), bytes)
}

/// # Safety
/// `ptr` and `len` are a `map_zeroed`'s, not yet given back.
#[cfg(not(target_os = "linux"))]
unsafe fn unmap(ptr: NonNull<u8>, len: usize) {
    let layout = std::alloc::Layout::from_size_align(len, 64).expect("a valid layout");
    // SAFETY: the caller's.
    unsafe { std::alloc::dealloc(ptr.as_ptr(), layout) };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    #[repr(C, align(64))]
    struct Line([f64; 8]);
    // SAFETY: f64s, for which zero bits are 0.0.
    unsafe impl Zeroable for Line {}

    #[test]
    fn arrays_are_zeroed_aligned_and_writable() {
        for len in [0usize, 1, 3, 1000, (HUGE / 64) - 1, HUGE / 64, 3 * HUGE / 64 + 5] {
            let mut a = HugeArray::<Line>::zeroed(len);
            assert_eq!(a.len(), len);
            assert_eq!(a.as_ptr() as usize % 64, 0, "len {len}: aligned to its element");
            if len * 64 >= HUGE {
                assert_eq!(a.as_ptr() as usize % HUGE, 0, "len {len}: a large array starts on a 2 MiB boundary");
            }
            assert!(a.iter().all(|l| *l == Line([0.0; 8])), "len {len}: zeroed");
            for (i, l) in a.iter_mut().enumerate() {
                l.0[7] = i as f64;
            }
            assert!(a.iter().enumerate().all(|(i, l)| l.0[7] == i as f64 && l.0[0] == 0.0));
        }
    }

    #[test]
    fn filled_vectors_hold_their_value() {
        for n in [0usize, 1, 1000, 3 * HUGE / 4 + 7] {
            let v = filled_vec(n, [0.25f32, -0.0, 1.0, 7.0]);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|c| c.map(f32::to_bits) == [0.25f32, -0.0, 1.0, 7.0].map(f32::to_bits)));
            let z = zeroed_vec::<[f32; 4]>(n);
            assert_eq!(z.len(), n);
            assert!(z.iter().all(|c| c.map(f32::to_bits) == [0; 4]));
            assert!(zeroed_vec::<u8>(n).iter().all(|&b| b == 0));
        }
    }
}
