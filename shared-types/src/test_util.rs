//! Test helpers shared by the sample modules.

use crate::{Sample, SampleError, LAYOUT_VERSION};

/// Names a group of `f64` values of a sample and gives mutable access to it.
pub type Field<S> = (&'static str, fn(&mut S) -> &mut [f64]);

/// Writes NaN, ±Inf and ±1e12 into every element of every field of `good`
/// in turn and asserts that validation rejects it, naming that element.
pub fn assert_rejects_bad_values<S: Sample + Copy>(good: S, fields: &[Field<S>]) {
    assert_eq!(good.validate(), Ok(()));
    for &(name, access) in fields {
        let mut probe = good;
        let len = access(&mut probe).len();
        for index in 0..len {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e12, -1e12] {
                let mut sample = good;
                access(&mut sample)[index] = bad;
                let named = match sample.validate() {
                    Err(SampleError::NonFinite { field, index: i })
                    | Err(SampleError::OutOfRange { field, index: i, .. }) => (field, i),
                    other => panic!("{name}[{index}] = {bad} gave {other:?}"),
                };
                assert_eq!(named, (name, index), "{bad} blamed on the wrong value");
            }
        }
    }
}

/// Asserts that `good` is rejected once its layout version is changed.
pub fn assert_rejects_foreign_version<S: Sample + Copy>(good: S) {
    for found in [0, LAYOUT_VERSION + 1] {
        let mut sample = good;
        sample.header_mut().layout_version = found;
        assert_eq!(sample.validate(), Err(SampleError::LayoutVersion { found, expected: LAYOUT_VERSION }));
    }
}
