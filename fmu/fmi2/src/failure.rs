//! The one place where a model's refusal ([`ModelError`]) becomes what the
//! master sees: the fmi2Status, the logged text and the instance's next
//! state. Every FMI function that calls into the model hands its error to
//! [`failure`] (through `Instance::refuse`, or directly for fmi2Instantiate,
//! which has no instance yet); none chooses a status or words a message of
//! its own for it.

use crate::model::ModelError;
use crate::types::fmi2Status;
use std::path::Path;

/// What the FMI function was doing when the model refused; decides the
/// wording around the model's reason.
#[derive(Clone, Copy, Debug)]
pub enum Context<'a> {
    /// A call into the model: "`call`: reason".
    Call(&'a str),
    /// fmi2Instantiate building the model from its resources folder.
    Instantiate { resources: &'a Path },
    /// An accessor of the variable table (fmi2Get*/fmi2Set*).
    Variable { call: &'a str, name: &'a str, vr: u32 },
    /// fmi2DoStep from `t` with step `h`; the model holds its state at `held`.
    Step { t: f64, h: f64, held: f64 },
}

/// The machine state an instance goes to after the refusal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    /// Stays where it is (a discarded step may be retried).
    Unchanged,
    /// Error (fmi2Error is sticky, FMI 2.0 section 2.1.3).
    Error,
    /// StepFailed: fmi2Terminated is true, the text is what
    /// fmi2GetStringStatus(fmi2PendingStatus) & co report.
    StepFailed,
    /// Fatal: only fmi2FreeInstance leads on.
    Fatal,
}

/// The status, log text and next state of one refusal.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub status: fmi2Status,
    pub text: String,
    pub next: Next,
}

/// Maps a model's refusal in `ctx` to the status the FMI function returns,
/// the text it logs (with that status) and the instance's next state:
///
/// | kind        | fmi2DoStep                          | elsewhere          |
/// |-------------|-------------------------------------|--------------------|
/// | `Discard`   | fmi2Discard, state unchanged        | the same           |
/// | `Terminate` | fmi2Discard, StepFailed             | fmi2Error, Error   |
/// | `Error`     | fmi2Error, Error                    | the same           |
/// | `Fatal`     | fmi2Fatal, Fatal                    | the same           |
///
/// (Model Exchange has no StepFailed: outside fmi2DoStep a model that
/// cannot go on is an error.)
pub fn failure(ctx: Context<'_>, e: &ModelError) -> Failure {
    use fmi2Status::{fmi2Discard, fmi2Error, fmi2Fatal};
    let m = e.reason();
    let (status, next) = match (e, ctx) {
        (ModelError::Discard(_), _) => (fmi2Discard, Next::Unchanged),
        (ModelError::Terminate(_), Context::Step { .. }) => (fmi2Discard, Next::StepFailed),
        (ModelError::Terminate(_) | ModelError::Error(_), _) => (fmi2Error, Next::Error),
        (ModelError::Fatal(_), _) => (fmi2Fatal, Next::Fatal),
    };
    let text = match ctx {
        Context::Call(call) => format!("{call}: {m}"),
        Context::Instantiate { resources } => {
            format!("fmi2Instantiate: cannot instantiate the model from resources '{}': {m}", resources.display())
        }
        Context::Variable { call, name, vr } => format!("{call}: variable '{name}' (vr {vr}): {m}"),
        Context::Step { t, h, held } => {
            let step = format!("fmi2DoStep: step from t={t} with h={h}");
            match next {
                Next::Unchanged => format!("{step} discarded: {m}"),
                Next::StepFailed => format!(
                    "{step} discarded and the simulation cannot go on (fmi2Terminated = true; the FMU holds its state at t={held}): {m}"
                ),
                Next::Error | Next::Fatal => format!("{step} failed: {m}"),
            }
        }
    };
    Failure { status, text, next }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2Status::*;

    fn all(m: &str) -> [ModelError; 4] {
        [
            ModelError::Discard(m.into()),
            ModelError::Terminate(m.into()),
            ModelError::Error(m.into()),
            ModelError::Fatal(m.into()),
        ]
    }

    /// Issue 9 item 3: each kind of model error gives its status, next
    /// state and text, in every context.
    #[test]
    fn each_error_kind_maps_to_its_status_state_and_text() {
        let step = Context::Step { t: 1.5, h: 0.25, held: 1.5 };
        let want = [
            (fmi2Discard, Next::Unchanged, "fmi2DoStep: step from t=1.5 with h=0.25 discarded: why"),
            (
                fmi2Discard,
                Next::StepFailed,
                "fmi2DoStep: step from t=1.5 with h=0.25 discarded and the simulation cannot go on (fmi2Terminated = true; the FMU holds its state at t=1.5): why",
            ),
            (fmi2Error, Next::Error, "fmi2DoStep: step from t=1.5 with h=0.25 failed: why"),
            (fmi2Fatal, Next::Fatal, "fmi2DoStep: step from t=1.5 with h=0.25 failed: why"),
        ];
        for (e, (status, next, text)) in all("why").iter().zip(want) {
            assert_eq!(failure(step, e), Failure { status, text: text.into(), next }, "{e:?}");
        }

        let call = Context::Call("fmi2GetDerivatives");
        let want = [
            (fmi2Discard, Next::Unchanged),
            (fmi2Error, Next::Error),
            (fmi2Error, Next::Error),
            (fmi2Fatal, Next::Fatal),
        ];
        for (e, (status, next)) in all("x out of range").iter().zip(want) {
            let f = failure(call, e);
            assert_eq!((f.status, f.next), (status, next), "{e:?}");
            assert_eq!(f.text, "fmi2GetDerivatives: x out of range");
        }

        let var = Context::Variable { call: "fmi2SetReal", name: "plate.h", vr: 7 };
        let f = failure(var, &ModelError::Error("value 1 is not allowed".into()));
        assert_eq!((f.status, f.next), (fmi2Error, Next::Error));
        assert_eq!(f.text, "fmi2SetReal: variable 'plate.h' (vr 7): value 1 is not allowed");

        let inst = Context::Instantiate { resources: Path::new("/r") };
        let f = failure(inst, &"no config".into());
        assert_eq!((f.status, f.next), (fmi2Error, Next::Error));
        assert_eq!(f.text, "fmi2Instantiate: cannot instantiate the model from resources '/r': no config");
    }

    /// A plain reason (String, &str) is an fmi2Error.
    #[test]
    fn a_plain_reason_is_an_error() {
        assert_eq!(ModelError::from("r"), ModelError::Error("r".into()));
        assert_eq!(ModelError::from(String::from("r")).to_string(), "r");
    }
}
