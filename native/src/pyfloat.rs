//! Python's `min` and `max` on two floats, which the ported kernels follow bit for bit.

/// Python's `min(a, b)`: `b` only when `b < a`, so a NaN `b` never wins and a NaN `a` stays.
pub fn py_min(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// Python's `max(a, b)`: `b` only when `b > a`.
pub fn py_max(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_stays_where_python_keeps_it() {
        assert_eq!(py_min(1.0, f64::NAN), 1.0);
        assert!(py_min(f64::NAN, 1.0).is_nan());
        assert_eq!(py_max(1.0, f64::NAN), 1.0);
        assert!(py_max(f64::NAN, 1.0).is_nan());
        assert_eq!(py_min(2.0, 1.0), 1.0);
        assert_eq!(py_max(1.0, 2.0), 2.0);
    }
}
