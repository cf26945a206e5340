//! `target`: the instrument `identify` chose, as one value. `identify` writes it, `align` moves
//! its pick point, `pick` and `detect_circles` read it: each through [`Target::read`] and
//! [`Target::write`], so a field is named once and a missing one is one error, never a silent
//! default (a missing `current_a` was recorded as 0 A while the magnet was energised at 0.8 A).

use rhai::{Dynamic, Map};

/// `target.id` (and `held`) for a part of the pile no code explains: an instrument to set
/// aside, not to deliver.
pub const UNKNOWN: &str = "unknown";

/// What identify chose.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The library id.
    pub id: String,
    /// This one instrument's name in the tray (`scissors-mayo`, or `scissors-mayo#2`).
    pub instance: String,
    /// Its kind (the bin it goes to).
    pub kind: String,
    /// The side up: `front` or `back`.
    pub side: String,
    /// The pick point in the robot frame, metres.
    pub x: f64,
    /// The pick point in the robot frame, metres.
    pub y: f64,
    /// The instrument's heading in the robot frame, radians.
    pub angle: f64,
    /// The pick point in the tray picture, pixels.
    pub u: f64,
    /// The pick point in the tray picture, pixels.
    pub v: f64,
    /// The magnet current its template calibrates, amperes.
    pub current_a: f64,
    /// Its weight, grams.
    pub weight_g: f64,
    /// Whether nothing lies on it.
    pub on_top: bool,
    /// Its centre in the tray picture, pixels.
    pub cx: f64,
    /// Its centre in the tray picture, pixels.
    pub cy: f64,
    /// Its code's corners in the robot frame (the code's own order), metres.
    pub code: Vec<[f64; 2]>,
    /// The code's text (empty when identified by shape).
    pub code_text: String,
    /// How identify knew it: `code` or `shape`.
    pub by: String,
    /// How sure identify was, 0…1 (1 for a code read).
    pub confidence: f64,
    /// Whether `align` has servoed the gripper onto it (the pick point is then the arm's).
    pub aligned: bool,
}

impl Target {
    /// Whether identify knows what it is (by its code).
    pub fn known(&self) -> bool {
        self.id != UNKNOWN
    }

    /// The blackboard's `target`, or why there is none to use.
    pub fn read(cx: &crate::bt::ActionContext<'_, impl Sized>) -> Result<Target, String> {
        match cx.get("target") {
            Some(d) if !d.is_unit() => Target::from_dynamic(&d),
            _ => Err("no `target`: identify one first".into()),
        }
    }

    /// Writes it to the blackboard's `target`.
    pub fn write(&self, cx: &mut crate::bt::ActionContext<'_, impl Sized>) -> Result<(), String> {
        cx.set("target", Dynamic::from_map(self.to_map()))
    }

    /// The blackboard's form: a map with a key per field (`aligned` only once aligned).
    pub fn to_map(&self) -> Map {
        let mut m = Map::new();
        m.insert("id".into(), self.id.clone().into());
        m.insert("instance".into(), self.instance.clone().into());
        m.insert("kind".into(), self.kind.clone().into());
        m.insert("side".into(), self.side.clone().into());
        m.insert("x".into(), self.x.into());
        m.insert("y".into(), self.y.into());
        m.insert("angle".into(), self.angle.into());
        m.insert("u".into(), self.u.into());
        m.insert("v".into(), self.v.into());
        m.insert("current_a".into(), self.current_a.into());
        m.insert("weight_g".into(), self.weight_g.into());
        m.insert("on_top".into(), self.on_top.into());
        m.insert("cx".into(), self.cx.into());
        m.insert("cy".into(), self.cy.into());
        let corners: rhai::Array = self
            .code
            .iter()
            .map(|[x, y]| Dynamic::from_array(vec![(*x).into(), (*y).into()]))
            .collect();
        m.insert("code".into(), corners.into());
        m.insert("code_text".into(), self.code_text.clone().into());
        m.insert("by".into(), self.by.clone().into());
        m.insert("confidence".into(), self.confidence.into());
        if self.aligned {
            m.insert("aligned".into(), true.into());
        }
        m
    }

    /// A `target` from the blackboard's form; an error names the first field missing or of
    /// the wrong type.
    pub fn from_dynamic(d: &Dynamic) -> Result<Target, String> {
        let Some(m) = d.clone().try_cast::<Map>() else {
            return Err(format!(
                "`target` is a {}, not what identify writes",
                d.type_name()
            ));
        };
        let field = |k: &str| {
            m.get(k)
                .cloned()
                .ok_or_else(|| format!("`target` has no `{k}`: identify writes it"))
        };
        let num = |k: &str| {
            let v = field(k)?;
            v.as_float()
                .ok()
                .or_else(|| v.as_int().ok().map(|i| i as f64))
                .ok_or_else(|| format!("`target.{k}` is a {}, not a number", v.type_name()))
        };
        let text = |k: &str| {
            let v = field(k)?;
            v.clone()
                .into_string()
                .map_err(|_| format!("`target.{k}` is a {}, not text", v.type_name()))
        };
        let code = field("code")?
            .try_cast::<rhai::Array>()
            .ok_or("`target.code` is not a list of corners")?
            .into_iter()
            .map(|c| {
                let a = c.try_cast::<rhai::Array>()?;
                Some([a.first()?.as_float().ok()?, a.get(1)?.as_float().ok()?])
            })
            .collect::<Option<Vec<_>>>()
            .ok_or("`target.code` has a corner that is not [x, y]")?;
        Ok(Target {
            id: text("id")?,
            instance: text("instance")?,
            kind: text("kind")?,
            side: text("side")?,
            x: num("x")?,
            y: num("y")?,
            angle: num("angle")?,
            u: num("u")?,
            v: num("v")?,
            current_a: num("current_a")?,
            weight_g: num("weight_g")?,
            on_top: field("on_top")?
                .as_bool()
                .map_err(|_| "`target.on_top` is not true or false".to_string())?,
            cx: num("cx")?,
            cy: num("cy")?,
            code,
            code_text: text("code_text")?,
            by: text("by")?,
            confidence: num("confidence")?,
            aligned: m
                .get("aligned")
                .and_then(|a| a.as_bool().ok())
                .unwrap_or(false),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Target {
        Target {
            id: "scissors-mayo".into(),
            instance: "scissors-mayo".into(),
            kind: "scissors".into(),
            side: "front".into(),
            x: 0.47,
            y: -0.01,
            angle: 0.8,
            u: 828.0,
            v: 524.0,
            current_a: 0.8,
            weight_g: 54.0,
            on_top: true,
            cx: 830.0,
            cy: 520.0,
            code: vec![[0.4, 0.0], [0.41, 0.0], [0.41, 0.01], [0.4, 0.01]],
            code_text: "SM1".into(),
            by: "code".into(),
            confidence: 1.0,
            aligned: false,
        }
    }

    #[test]
    fn a_target_reads_back_as_itself() {
        let t = sample();
        assert_eq!(
            Target::from_dynamic(&Dynamic::from_map(t.to_map())),
            Ok(t.clone())
        );
        let aligned = Target { aligned: true, ..t };
        assert_eq!(
            Target::from_dynamic(&Dynamic::from_map(aligned.to_map())),
            Ok(aligned)
        );
    }

    #[test]
    fn a_missing_or_wrong_field_is_named() {
        let mut m = sample().to_map();
        m.remove("current_a");
        assert_eq!(
            Target::from_dynamic(&Dynamic::from_map(m)),
            Err("`target` has no `current_a`: identify writes it".into())
        );
        let mut m = sample().to_map();
        m.insert("x".into(), "far".into());
        assert!(
            Target::from_dynamic(&Dynamic::from_map(m))
                .unwrap_err()
                .contains("`target.x`")
        );
        assert!(Target::from_dynamic(&Dynamic::from(3_i64)).is_err());
    }
}
