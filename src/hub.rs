//! Prescribed hub motion: angular velocity ω(t) (rad/s) and acceleration
//! ω̇(t) (rad/s²), and the scene document of `plate simulate`.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Why a scene document (`plate simulate --scene`) is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// Not JSON, or not the shape of a scene (serde's message).
    #[error("scene: {0}")]
    Syntax(String),
    /// A field's value is not allowed.
    #[error("scene field `{field}`: {reason}")]
    Field { field: &'static str, reason: String },
    /// The columns of a table profile differ in length or are empty.
    #[error("scene fields `t`, `omega`, `omega_dot`: need equal, non-zero lengths")]
    TableLengths,
}

fn field(field: &'static str, reason: String) -> SceneError {
    SceneError::Field { field, reason }
}

/// Hub motion as a function of time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "profile", rename_all = "lowercase", deny_unknown_fields)]
pub enum Profile {
    /// ω = omega, ω̇ = 0.
    Constant { omega: f64 },
    /// The paper's spin-up (docs/model.md §7):
    /// ω = (Ω_s/t*)(t − (t*/2π) sin(2πt/t*)) for t < t*, Ω_s after.
    Spinup { omega_s: f64, t_ramp: f64 },
    /// Piecewise-linear ω and ω̇ through the samples (held outside).
    Table { t: Vec<f64>, omega: Vec<f64>, omega_dot: Vec<f64> },
    /// The FMU's input model between communication points:
    /// ω = omega0 + omega_dot (t − t0), ω̇ = omega_dot.
    Ramp { t0: f64, omega0: f64, omega_dot: f64 },
}

impl Profile {
    /// (ω, ω̇) at time t.
    pub fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Profile::Constant { omega } => (*omega, 0.0),
            Profile::Spinup { omega_s, t_ramp } => {
                if t >= *t_ramp {
                    (*omega_s, 0.0)
                } else if t <= 0.0 {
                    (0.0, 0.0)
                } else {
                    let k = omega_s / t_ramp;
                    let ph = 2.0 * PI * t / t_ramp;
                    (k * (t - t_ramp / (2.0 * PI) * ph.sin()), k * (1.0 - ph.cos()))
                }
            }
            Profile::Table { t: ts, omega, omega_dot } => {
                let n = ts.len();
                if t <= ts[0] {
                    return (omega[0], omega_dot[0]);
                }
                if t >= ts[n - 1] {
                    return (omega[n - 1], omega_dot[n - 1]);
                }
                let k = ts.partition_point(|&x| x <= t).clamp(1, n - 1);
                let s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                (omega[k - 1] + s * (omega[k] - omega[k - 1]), omega_dot[k - 1] + s * (omega_dot[k] - omega_dot[k - 1]))
            }
            Profile::Ramp { t0, omega0, omega_dot } => (omega0 + omega_dot * (t - t0), *omega_dot),
        }
    }

    pub fn validate(&self) -> Result<(), SceneError> {
        let fin = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(field(name, format!("value {v} must be finite")))
            }
        };
        match self {
            Profile::Constant { omega } => fin("omega", *omega),
            Profile::Spinup { omega_s, t_ramp } => {
                fin("omega_s", *omega_s)?;
                if !(t_ramp.is_finite() && *t_ramp > 0.0) {
                    return Err(field("t_ramp", format!("value {t_ramp} must be > 0 s")));
                }
                Ok(())
            }
            Profile::Table { t, omega, omega_dot } => {
                if t.is_empty() || t.len() != omega.len() || t.len() != omega_dot.len() {
                    return Err(SceneError::TableLengths);
                }
                if t.windows(2).any(|w| !(w[1] > w[0])) {
                    return Err(field("t", "must be strictly increasing".into()));
                }
                for v in t.iter().chain(omega).chain(omega_dot) {
                    fin("t/omega/omega_dot", *v)?;
                }
                Ok(())
            }
            Profile::Ramp { t0, omega0, omega_dot } => {
                fin("t0", *t0)?;
                fin("omega0", *omega0)?;
                fin("omega_dot", *omega_dot)
            }
        }
    }
}

/// A run of `plate simulate`: hub motion, end time and output interval (s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    #[serde(flatten)]
    pub profile: Profile,
    pub t_end: f64,
    pub dt_out: f64,
}

impl Scene {
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let s: Scene = serde_json::from_str(text).map_err(|e| SceneError::Syntax(e.to_string()))?;
        s.profile.validate()?;
        if !(s.t_end.is_finite() && s.t_end > 0.0) {
            return Err(field("t_end", format!("value {} must be > 0 s", s.t_end)));
        }
        if !(s.dt_out.is_finite() && s.dt_out > 0.0 && s.dt_out <= s.t_end) {
            return Err(field("dt_out", format!("value {} must lie in (0, t_end] s", s.dt_out)));
        }
        Ok(s)
    }

    /// The paper's scene (docs/model.md §7): Ω_s = 2π·60/60 rad/s, t* = 25 s.
    pub fn paper() -> Scene {
        Scene { profile: Profile::Spinup { omega_s: 2.0 * PI * 60.0 / 60.0, t_ramp: 25.0 }, t_end: 30.0, dt_out: 0.001 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 9 item 3: the typed scene errors display today's texts.
    #[test]
    fn scene_error_display_is_the_exact_text() {
        let e = Scene::from_json(r#"{"profile":"constant","omega":1,"t_end":-1,"dt_out":0.1}"#).unwrap_err();
        assert_eq!(e, SceneError::Field { field: "t_end", reason: "value -1 must be > 0 s".into() });
        assert_eq!(e.to_string(), "scene field `t_end`: value -1 must be > 0 s");
        let e =
            Scene::from_json(r#"{"profile":"table","t":[0,1],"omega":[0],"omega_dot":[2,2],"t_end":1,"dt_out":0.1}"#)
                .unwrap_err();
        assert_eq!(e.to_string(), "scene fields `t`, `omega`, `omega_dot`: need equal, non-zero lengths");
        let e = Scene::from_json(r#"{"profile":"spinup","omega_s":1,"t_ramp":0,"t_end":1,"dt_out":0.1}"#).unwrap_err();
        assert_eq!(e.to_string(), "scene field `t_ramp`: value 0 must be > 0 s");
        let e = Scene::from_json("{").unwrap_err();
        assert!(matches!(e, SceneError::Syntax(_)) && e.to_string().starts_with("scene: "), "{e}");
    }

    #[test]
    fn spinup_is_smooth_and_consistent() {
        let p = Scene::paper().profile;
        let (w_end, wd_end) = p.eval(25.0);
        assert!((w_end - 2.0 * PI).abs() < 1e-12 && wd_end == 0.0);
        // ω̇ is the derivative of ω (central differences)
        for t in [0.5, 7.0, 12.5, 24.0] {
            let h = 1e-5;
            let fd = (p.eval(t + h).0 - p.eval(t - h).0) / (2.0 * h);
            assert!((fd - p.eval(t).1).abs() < 1e-8, "t={t}");
        }
        // continuous at the end of the ramp: ω̇(t*) from the left is 0
        assert!(p.eval(25.0 - 1e-9).1.abs() < 1e-8);
    }

    #[test]
    fn scene_parses_interface_example() {
        let s = Scene::from_json(
            r#"{"profile": "spinup", "omega_s": 6.283, "t_ramp": 25.0, "t_end": 30.0, "dt_out": 0.001}"#,
        )
        .unwrap();
        assert_eq!(s.t_end, 30.0);
        let t =
            Scene::from_json(r#"{"profile":"table","t":[0,1],"omega":[0,2],"omega_dot":[2,2],"t_end":1,"dt_out":0.1}"#)
                .unwrap();
        assert_eq!(t.profile.eval(0.5), (1.0, 2.0));
        assert!(Scene::from_json(r#"{"profile":"constant","omega":1,"t_end":-1,"dt_out":0.1}"#).is_err());
    }
}
