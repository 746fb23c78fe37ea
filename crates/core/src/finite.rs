//! The guard every JSON writer of regroup passes first: no NaN or infinity may reach an output.
//!
//! serde_json writes a non-finite number as `null`, silently, so a diverged value would become
//! a missing one in results.json. [`check_finite`] walks any `Serialize` value with a serializer
//! that produces nothing and fails on the first non-finite `f32`/`f64`, and
//! serde_path_to_error names where it was (`cases[3].methods[1].energy`).

use serde::Serialize;
use serde::ser;

/// A non-finite number found in a value about to be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path} is {value}, not a finite number; nothing was written")]
pub struct NonFinite {
    /// Where in the value, as `field.list[index].field`.
    pub path: String,
    /// The number (NaN or an infinity).
    pub value: f64,
}

/// `Ok` if every floating-point number in `value` is finite; else where the first one is not.
pub fn check_finite<T: Serialize + ?Sized>(value: &T) -> Result<(), NonFinite> {
    serde_path_to_error::serialize(value, FiniteCheck).map_err(|e| NonFinite {
        path: e.path().to_string(),
        value: e.inner().0,
    })
}

/// The serializer's error: the offending number.
#[derive(Debug)]
struct Found(f64);

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "non-finite number {}", self.0)
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        // A custom error from a Serialize implementation: not ours to judge, but it must stop
        // the walk; NaN marks it.
        Found(f64::NAN)
    }
}

/// A serializer that writes nothing and fails on non-finite numbers.
#[derive(Clone, Copy)]
struct FiniteCheck;

type Done = Result<(), Found>;

fn number(v: f64) -> Done {
    if v.is_finite() { Ok(()) } else { Err(Found(v)) }
}

impl ser::Serializer for FiniteCheck {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_bool(self, _: bool) -> Done {
        Ok(())
    }
    fn serialize_i8(self, _: i8) -> Done {
        Ok(())
    }
    fn serialize_i16(self, _: i16) -> Done {
        Ok(())
    }
    fn serialize_i32(self, _: i32) -> Done {
        Ok(())
    }
    fn serialize_i64(self, _: i64) -> Done {
        Ok(())
    }
    fn serialize_u8(self, _: u8) -> Done {
        Ok(())
    }
    fn serialize_u16(self, _: u16) -> Done {
        Ok(())
    }
    fn serialize_u32(self, _: u32) -> Done {
        Ok(())
    }
    fn serialize_u64(self, _: u64) -> Done {
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Done {
        number(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Done {
        number(v)
    }
    fn serialize_char(self, _: char) -> Done {
        Ok(())
    }
    fn serialize_str(self, _: &str) -> Done {
        Ok(())
    }
    fn serialize_bytes(self, _: &[u8]) -> Done {
        Ok(())
    }
    fn serialize_none(self) -> Done {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Done {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Done {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Done {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Done {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> Done {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        v: &T,
    ) -> Done {
        v.serialize(self)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Found> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self, Found> {
        Ok(self)
    }
}

impl ser::SerializeSeq for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTuple for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeTupleVariant for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeMap for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Done {
        k.serialize(*self)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeStruct for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, _: &'static str, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

impl ser::SerializeStructVariant for FiniteCheck {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, _: &'static str, v: &T) -> Done {
        v.serialize(*self)
    }
    fn end(self) -> Done {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Inner {
        energy: f64,
        pair: Option<[f64; 2]>,
    }

    #[derive(Serialize)]
    struct Outer {
        name: &'static str,
        cases: Vec<Inner>,
        by_name: BTreeMap<String, f32>,
    }

    fn outer(energy: f64, pair: Option<[f64; 2]>, extra: f32) -> Outer {
        Outer {
            name: "x",
            cases: vec![
                Inner {
                    energy: 1.0,
                    pair: None,
                },
                Inner { energy, pair },
            ],
            by_name: [("k".to_owned(), extra)].into_iter().collect(),
        }
    }

    #[test]
    fn finite_values_pass() {
        assert_eq!(check_finite(&outer(2.0, Some([1.0, 2.0]), 3.0)), Ok(()));
    }

    #[test]
    fn each_non_finite_number_is_named_by_its_path() {
        let err = check_finite(&outer(f64::NAN, None, 0.0)).unwrap_err();
        assert_eq!(err.path, "cases[1].energy");
        assert!(err.value.is_nan());
        assert!(err.to_string().contains("cases[1].energy is NaN"));

        let err = check_finite(&outer(1.0, Some([0.0, f64::INFINITY]), 0.0)).unwrap_err();
        // Fixed-size arrays are tuples to serde, whose elements the path does not index.
        assert_eq!(err.path, "cases[1].pair");
        assert!(err.value.is_infinite() && err.value > 0.0);

        let err = check_finite(&outer(1.0, None, f32::NEG_INFINITY)).unwrap_err();
        assert_eq!(err.path, "by_name.k");
        assert!(err.value.is_infinite() && err.value < 0.0);
    }
}
