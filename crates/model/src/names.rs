//! Enums whose variants are named in one list: [`named_enum!`](crate::named_enum).

/// Declares a fieldless enum whose variants each carry one name, and derives from that one
/// list everything that spells them: `NAMES` and `ALL` (in the order of the variants),
/// `name()`, `FromStr` (an unknown name is an [`Error::InvalidParameter`](crate::Error)
/// that names the setting and lists the allowed names), `Display`, and serde's
/// `Serialize`/`Deserialize` as the name (so a file, the command line and Python read and
/// write the same spelling, and a bad name gets the same message from each).
///
/// ```
/// irs_uav_model::named_enum! {
///     /// A colour.
///     #[derive(Clone, Copy, Debug, PartialEq, Eq)]
///     pub enum Colour as "colour" {
///         /// Setup (a).
///         Blue = "blue",
///         /// Setup (b).
///         Red = "red",
///     }
/// }
/// assert_eq!(Colour::NAMES, ["blue", "red"]);
/// assert_eq!("red".parse::<Colour>().unwrap(), Colour::Red);
/// assert_eq!(Colour::Blue.to_string(), "blue");
/// let e = "green".parse::<Colour>().unwrap_err().to_string();
/// assert_eq!(e, "invalid parameter `colour` = green: allowed blue or red");
/// ```
#[macro_export]
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $Enum:ident as $setting:literal {
            $( $(#[$variant_meta:meta])* $Variant:ident = $name:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $Enum {
            $( $(#[$variant_meta])* $Variant ),+
        }

        impl $Enum {
            /// Every name, in the order of the variants.
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];
            /// Every variant, in the order of [`Self::NAMES`].
            pub const ALL: [$Enum; [$($name),+].len()] = [$($Enum::$Variant),+];

            /// The variant's name.
            pub fn name(self) -> &'static str {
                match self {
                    $( $Enum::$Variant => $name ),+
                }
            }
        }

        impl ::std::str::FromStr for $Enum {
            type Err = $crate::Error;

            fn from_str(name: &str) -> $crate::Result<$Enum> {
                $Enum::ALL
                    .into_iter()
                    .find(|v| v.name() == name)
                    .ok_or_else(|| {
                        $crate::Error::invalid($setting, name, $crate::names::one_of(&$Enum::NAMES))
                    })
            }
        }

        impl ::std::fmt::Display for $Enum {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl $crate::names::__serde::Serialize for $Enum {
            fn serialize<S: $crate::names::__serde::Serializer>(
                &self,
                serializer: S,
            ) -> ::std::result::Result<S::Ok, S::Error> {
                serializer.serialize_str(self.name())
            }
        }

        impl<'de> $crate::names::__serde::Deserialize<'de> for $Enum {
            fn deserialize<D: $crate::names::__serde::Deserializer<'de>>(
                deserializer: D,
            ) -> ::std::result::Result<$Enum, D::Error> {
                let name = <::std::string::String as $crate::names::__serde::Deserialize>::deserialize(
                    deserializer,
                )?;
                name.parse()
                    .map_err(<D::Error as $crate::names::__serde::de::Error>::custom)
            }
        }
    };
}

#[doc(hidden)]
pub use serde as __serde;

/// `a`, `a or b`, `a, b or c`: the allowed names of an error message.
pub fn one_of(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [only] => (*only).to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}
