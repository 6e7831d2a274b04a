//! The scene's effect list as one enum assembled from effect types defined anywhere
//! ([`effect_registry!`](crate::effect_registry)): one line per effect.
//!
//! Each listed type is the effect's scene entry (a serde unit struct or struct implementing
//! [`EffectParams`](crate::effect::EffectParams)); its variant is written in scenes as the type's
//! own shape, `Rotation` or `Gravity(g: (0.0, 0.0, -9.81))`, exactly as a unit or struct
//! variant of a derived enum. [`AsVariant`] and [`VariantSerializer`] adapt the type's derived
//! serde code to the variant.

use serde::de::{self, Deserializer, VariantAccess, Visitor};
use serde::ser::{self, Impossible, Serializer};

/// Lists the effects a scene may name, one `Variant(path::Type)` per line, and generates the
/// enum with serde, `Clone`, `PartialEq`, `Debug` and [`EffectEntry`](crate::scene::EffectEntry).
#[macro_export]
macro_rules! effect_registry {
    ($(#[$m:meta])* $vis:vis enum $name:ident { $( $(#[$vm:meta])* $var:ident ( $ty:ty ) ),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq)]
        $vis enum $name { $( $(#[$vm])* $var($ty) ),* }

        impl $name {
            /// The variant names, as written in scenes.
            pub const VARIANTS: &'static [&'static str] = &[$(stringify!($var)),*];
        }

        impl $crate::scene::EffectEntry for $name {
            fn params(&self) -> &dyn $crate::effect::EffectParams {
                match self { $( $name::$var(x) => x ),* }
            }
        }

        impl ::serde::Serialize for $name {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> ::std::result::Result<S::Ok, S::Error> {
                let variant = |v: &'static str| $crate::scene::registry::VariantSerializer {
                    inner: s,
                    name: stringify!($name),
                    index: $name::VARIANTS.iter().position(|x| *x == v).unwrap_or(0) as u32,
                    variant: v,
                };
                match self { $( $name::$var(x) => ::serde::Serialize::serialize(x, variant(stringify!($var))) ),* }
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $name {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::std::result::Result<Self, D::Error> {
                struct V;
                impl<'de> ::serde::de::Visitor<'de> for V {
                    type Value = $name;
                    fn expecting(&self, f: &mut ::std::fmt::Formatter) -> ::std::fmt::Result {
                        f.write_str("an effect")
                    }
                    fn visit_enum<A: ::serde::de::EnumAccess<'de>>(self, a: A) -> ::std::result::Result<$name, A::Error> {
                        let (tag, va): ($crate::scene::registry::VariantName, _) = a.variant()?;
                        match tag.0.as_str() {
                            $( stringify!($var) => <$ty as ::serde::Deserialize>::deserialize(
                                $crate::scene::registry::AsVariant(va)).map($name::$var), )*
                            other => Err(<A::Error as ::serde::de::Error>::unknown_variant(other, $name::VARIANTS)),
                        }
                    }
                }
                d.deserialize_enum(stringify!($name), $name::VARIANTS, V)
            }
        }
    };
}

/// An enum variant's name, read as an identifier (as formats write variant tags).
pub struct VariantName(pub String);

impl<'de> serde::Deserialize<'de> for VariantName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = VariantName;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an effect name")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<VariantName, E> {
                Ok(VariantName(v.to_string()))
            }
        }
        d.deserialize_identifier(V)
    }
}

/// A deserializer over one enum variant's content that reads a unit struct from a unit variant
/// and a struct from a struct variant.
pub struct AsVariant<A>(pub A);

impl<'de, A: VariantAccess<'de>> Deserializer<'de> for AsVariant<A> {
    type Error = A::Error;

    fn deserialize_any<V: Visitor<'de>>(self, _v: V) -> Result<V::Value, A::Error> {
        Err(de::Error::custom(
            "effect parameters must be a unit or a struct type",
        ))
    }
    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        v: V,
    ) -> Result<V::Value, A::Error> {
        self.0.unit_variant()?;
        v.visit_unit()
    }
    fn deserialize_unit<V: Visitor<'de>>(self, v: V) -> Result<V::Value, A::Error> {
        self.0.unit_variant()?;
        v.visit_unit()
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, A::Error> {
        self.0.struct_variant(fields, v)
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

/// A serializer that writes a unit struct as a unit variant and a struct as a struct variant
/// of the enum `name`.
pub struct VariantSerializer<S> {
    /// The format's serializer.
    pub inner: S,
    /// Enum name.
    pub name: &'static str,
    /// Variant index.
    pub index: u32,
    /// Variant name.
    pub variant: &'static str,
}

/// The fields of a struct written as a struct variant.
pub struct StructVariant<T>(T);

impl<T: ser::SerializeStructVariant> ser::SerializeStruct for StructVariant<T> {
    type Ok = T::Ok;
    type Error = T::Error;
    fn serialize_field<U: ?Sized + ser::Serialize>(
        &mut self,
        key: &'static str,
        value: &U,
    ) -> Result<(), T::Error> {
        self.0.serialize_field(key, value)
    }
    fn skip_field(&mut self, key: &'static str) -> Result<(), T::Error> {
        self.0.skip_field(key)
    }
    fn end(self) -> Result<T::Ok, T::Error> {
        self.0.end()
    }
}

fn shape<E: ser::Error>() -> E {
    ser::Error::custom("effect parameters must be a unit or a struct type")
}

macro_rules! refuse {
    ($($f:ident($($t:ty),*)),* $(,)?) => {
        $(fn $f(self, $(_: $t),*) -> Result<S::Ok, S::Error> { Err(shape()) })*
    };
}

impl<S: Serializer> Serializer for VariantSerializer<S> {
    type Ok = S::Ok;
    type Error = S::Error;
    type SerializeSeq = Impossible<S::Ok, S::Error>;
    type SerializeTuple = Impossible<S::Ok, S::Error>;
    type SerializeTupleStruct = Impossible<S::Ok, S::Error>;
    type SerializeTupleVariant = Impossible<S::Ok, S::Error>;
    type SerializeMap = Impossible<S::Ok, S::Error>;
    type SerializeStruct = StructVariant<S::SerializeStructVariant>;
    type SerializeStructVariant = Impossible<S::Ok, S::Error>;

    fn serialize_unit_struct(self, _name: &'static str) -> Result<S::Ok, S::Error> {
        self.inner
            .serialize_unit_variant(self.name, self.index, self.variant)
    }
    fn serialize_unit(self) -> Result<S::Ok, S::Error> {
        self.inner
            .serialize_unit_variant(self.name, self.index, self.variant)
    }
    fn serialize_struct(
        self,
        _name: &'static str,
        len: usize,
    ) -> Result<Self::SerializeStruct, S::Error> {
        self.inner
            .serialize_struct_variant(self.name, self.index, self.variant, len)
            .map(StructVariant)
    }
    refuse! {
        serialize_bool(bool), serialize_i8(i8), serialize_i16(i16), serialize_i32(i32),
        serialize_i64(i64), serialize_u8(u8), serialize_u16(u16), serialize_u32(u32),
        serialize_u64(u64), serialize_f32(f32), serialize_f64(f64), serialize_char(char),
        serialize_str(&str), serialize_bytes(&[u8]), serialize_none(),
        serialize_unit_variant(&'static str, u32, &'static str),
    }
    fn serialize_some<T: ?Sized + ser::Serialize>(self, _: &T) -> Result<S::Ok, S::Error> {
        Err(shape())
    }
    fn serialize_newtype_struct<T: ?Sized + ser::Serialize>(
        self,
        _: &'static str,
        _: &T,
    ) -> Result<S::Ok, S::Error> {
        Err(shape())
    }
    fn serialize_newtype_variant<T: ?Sized + ser::Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<S::Ok, S::Error> {
        Err(shape())
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, S::Error> {
        Err(shape())
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, S::Error> {
        Err(shape())
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, S::Error> {
        Err(shape())
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, S::Error> {
        Err(shape())
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, S::Error> {
        Err(shape())
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, S::Error> {
        Err(shape())
    }
}
