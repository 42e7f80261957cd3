//! MakeHuman macro parameters and the weights they give each macro target.
//!
//! MakeHuman (`macro.json`, `humanmodifier.py`) splits each variable's range [0, 1] into
//! segments; inside a segment the value is a linear blend of the segment's low and high labels
//! (`(b - v) / (b - a)` and `(v - a) / (b - a)`), and an empty label means "no target". A target
//! named `universal-male-young-averagemuscle-averageweight` gets the product of its labels'
//! weights (`universal` weighs 1), and race labels weigh the normalised race weights.

use crate::body::MacroVariable;
use crate::{Error, Result};
use std::collections::HashMap;

/// The macro shape parameters, each in [0, 1] (MakeHuman's defaults are 0.5 and races 1/3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MacroParams {
    /// 0 female, 1 male. Default: `0.5`.
    pub gender: f32,
    /// 0 one year, 0.1875 eleven, 0.5 twenty-five, 1 ninety. Default: `0.5`.
    pub age: f32,
    /// Muscularity. Default: `0.5`.
    pub muscle: f32,
    /// Body weight. Default: `0.5`.
    pub weight: f32,
    /// Height. Default: `0.5`.
    pub height: f32,
    /// Body proportions, 0 uncommon, 1 ideal. Default: `0.5`.
    pub proportions: f32,
    /// African race weight. Default: `1/3`.
    pub african: f32,
    /// Asian race weight. Default: `1/3`.
    pub asian: f32,
    /// Caucasian race weight. Default: `1/3`.
    pub caucasian: f32,
}

impl Default for MacroParams {
    fn default() -> Self {
        MacroParams {
            gender: 0.5,
            age: 0.5,
            muscle: 0.5,
            weight: 0.5,
            height: 0.5,
            proportions: 0.5,
            african: 1.0 / 3.0,
            asian: 1.0 / 3.0,
            caucasian: 1.0 / 3.0,
        }
    }
}

/// Names accepted by [`MacroParams::set`], in order.
pub const MACRO_NAMES: [&str; 9] = [
    "gender",
    "age",
    "muscle",
    "weight",
    "height",
    "proportions",
    "african",
    "asian",
    "caucasian",
];

impl MacroParams {
    /// Sets one parameter by name, checking its range.
    pub fn set(&mut self, name: &str, value: f32) -> Result<()> {
        if !(0.0..=1.0).contains(&value) {
            return Err(Error::ShapeParameter {
                name: name.into(),
                value,
                min: 0.0,
                max: 1.0,
            });
        }
        let slot = match name {
            "gender" => &mut self.gender,
            "age" => &mut self.age,
            "muscle" => &mut self.muscle,
            "weight" => &mut self.weight,
            "height" => &mut self.height,
            "proportions" => &mut self.proportions,
            "african" => &mut self.african,
            "asian" => &mut self.asian,
            "caucasian" => &mut self.caucasian,
            _ => {
                return Err(Error::InvalidArgument(format!(
                    "unknown shape parameter `{name}`; known: {}",
                    MACRO_NAMES.join(", ")
                )));
            }
        };
        *slot = value;
        Ok(())
    }

    /// Parses `gender=0.2,weight=0.7` over the defaults.
    pub fn parse(spec: &str) -> Result<Self> {
        let mut p = MacroParams::default();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (k, v) = item.split_once('=').ok_or_else(|| {
                Error::InvalidArgument(format!("shape item `{item}` is not NAME=VALUE"))
            })?;
            let v: f32 = v.trim().parse().map_err(|_| {
                Error::InvalidArgument(format!("shape value `{v}` of `{k}` is not a number"))
            })?;
            if !v.is_finite() {
                return Err(Error::ShapeParameter {
                    name: k.trim().into(),
                    value: v,
                    min: 0.0,
                    max: 1.0,
                });
            }
            p.set(k.trim(), v)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// Checks every range and that the race weights do not all vanish.
    pub fn validate(&self) -> Result<()> {
        let vals = [
            self.gender,
            self.age,
            self.muscle,
            self.weight,
            self.height,
            self.proportions,
            self.african,
            self.asian,
            self.caucasian,
        ];
        for (name, v) in MACRO_NAMES.iter().zip(vals) {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::ShapeParameter {
                    name: (*name).into(),
                    value: v,
                    min: 0.0,
                    max: 1.0,
                });
            }
        }
        if self.african + self.asian + self.caucasian <= 1e-6 {
            return Err(Error::InvalidArgument(
                "the three race weights cannot all be zero".into(),
            ));
        }
        Ok(())
    }

    fn value_of(&self, variable: &str) -> Option<f32> {
        Some(match variable {
            "gender" => self.gender,
            "age" => self.age,
            "muscle" => self.muscle,
            "weight" => self.weight,
            "height" => self.height,
            "proportions" => self.proportions,
            _ => return None,
        })
    }

    /// Weight of every label (`male`, `young`, `maxheight`, `caucasian`, ...).
    pub fn label_weights(&self, macros: &[MacroVariable]) -> HashMap<String, f32> {
        let mut w = HashMap::new();
        for var in macros {
            let Some(v) = self.value_of(&var.name) else {
                continue;
            };
            for (lo, hi, low, high) in segments(var) {
                let (wl, wh) = if v < lo || v > hi {
                    (0.0, 0.0)
                } else {
                    ((hi - v) / (hi - lo), (v - lo) / (hi - lo))
                };
                // A value on a shared boundary belongs to both segments with weight 1 on the
                // shared label, so take the larger instead of summing.
                for (label, x) in [(low, wl), (high, wh)] {
                    if !label.is_empty() {
                        let e = w.entry(label.clone()).or_insert(0.0f32);
                        *e = e.max(x);
                    }
                }
            }
        }
        let race_sum = self.african + self.asian + self.caucasian;
        w.insert("african".into(), self.african / race_sum);
        w.insert("asian".into(), self.asian / race_sum);
        w.insert("caucasian".into(), self.caucasian / race_sum);
        w.insert("universal".into(), 1.0);
        w
    }

    /// Weight of one target by its name: the product of its labels' weights.
    pub fn target_weight(labels: &HashMap<String, f32>, target_name: &str) -> f32 {
        target_name
            .split('-')
            .map(|l| labels.get(l).copied().unwrap_or(0.0))
            .product()
    }
}

/// Segments of a variable as `(a, b, low, high)` with clean boundaries: `macro.json` leaves
/// small gaps between segments (0.4999 | 0.50, 0.49 | 0.51); the boundary is their midpoint.
fn segments(var: &MacroVariable) -> Vec<(f32, f32, &String, &String)> {
    let n = var.parts.len();
    (0..n)
        .map(|i| {
            let p = &var.parts[i];
            let a = if i == 0 {
                0.0
            } else {
                0.5 * (var.parts[i - 1].highest + p.lowest)
            };
            let b = if i + 1 == n {
                1.0
            } else {
                0.5 * (p.highest + var.parts[i + 1].lowest)
            };
            (a, b, &p.low, &p.high)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::MacroPart;

    fn part(lowest: f32, highest: f32, low: &str, high: &str) -> MacroPart {
        MacroPart {
            lowest,
            highest,
            low: low.into(),
            high: high.into(),
        }
    }

    fn macros() -> Vec<MacroVariable> {
        vec![
            MacroVariable {
                name: "gender".into(),
                parts: vec![part(-0.01, 1.01, "female", "male")],
            },
            MacroVariable {
                name: "age".into(),
                parts: vec![
                    part(-0.01, 0.187_499_8, "baby", "child"),
                    part(0.187_499_9, 0.49998, "child", "young"),
                    part(0.49999, 1.01, "young", "old"),
                ],
            },
            MacroVariable {
                name: "height".into(),
                parts: vec![
                    part(-0.01, 0.49, "minheight", ""),
                    part(0.51, 1.01, "", "maxheight"),
                ],
            },
        ]
    }

    #[test]
    fn makehuman_age_weights() {
        let m = macros();
        let mut p = MacroParams::default();
        let w = p.label_weights(&m);
        assert!(
            (w["young"] - 1.0).abs() < 1e-4 && w["old"].abs() < 1e-4 && w["child"].abs() < 1e-4
        );
        p.age = 0.75;
        let w = p.label_weights(&m);
        assert!((w["young"] - 0.5).abs() < 1e-4 && (w["old"] - 0.5).abs() < 1e-4);
        p.age = 0.1;
        let w = p.label_weights(&m);
        // MakeHuman: baby = 1 - 5.333 a, child = 5.333 a.
        assert!((w["baby"] - (1.0 - 0.1 / 0.1875)).abs() < 1e-4);
        assert!((w["child"] - 0.1 / 0.1875).abs() < 1e-4);
    }

    #[test]
    fn height_has_no_average_target() {
        let m = macros();
        let mut p = MacroParams::default();
        assert!(p.label_weights(&m)["maxheight"].abs() < 1e-4);
        p.height = 0.2;
        let w = p.label_weights(&m);
        assert!((w["minheight"] - 0.6).abs() < 1e-4);
        assert!(w["maxheight"].abs() < 1e-6);
    }

    #[test]
    fn target_weight_is_the_product_of_labels() {
        let m = macros();
        let p = MacroParams {
            gender: 0.8,
            ..Default::default()
        };
        let w = p.label_weights(&m);
        let t = MacroParams::target_weight(&w, "caucasian-male-young");
        assert!((t - 0.8 / 3.0).abs() < 1e-5);
        assert!((MacroParams::target_weight(&w, "universal-female-young") - 0.2).abs() < 1e-5);
    }

    #[test]
    fn out_of_range_is_an_error() {
        assert!(matches!(
            MacroParams::parse("gender=1.5"),
            Err(Error::ShapeParameter { .. })
        ));
        assert!(matches!(
            MacroParams::parse("weight=nan"),
            Err(Error::ShapeParameter { .. })
        ));
        assert!(matches!(
            MacroParams::parse("colour=0.5"),
            Err(Error::InvalidArgument(_))
        ));
        assert!(matches!(
            MacroParams::parse("gender"),
            Err(Error::InvalidArgument(_))
        ));
        let p = MacroParams::parse("gender=0.2, weight=0.7").unwrap();
        assert_eq!((p.gender, p.weight, p.age), (0.2, 0.7, 0.5));
    }
}
