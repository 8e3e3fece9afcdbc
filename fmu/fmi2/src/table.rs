//! The variable table of a model: for every variable its description (what
//! modelDescription.xml says: [`Variable`]) and how the layer reads and writes
//! it ([`Access`]), in one row. The layer dispatches `fmi2Get*`/`fmi2Set*` on
//! it, [`crate::model_description`] writes the XML from it, and a model's own
//! tools (CSV columns, documentation) read it; nothing about a variable is
//! written in a second place.

use crate::model::{Causality, Dependency, Initial, ModelError, ModelInfo, VarKind, VarType, Variability, Variable};
use std::collections::HashMap;

/// Reads the variable of a row: `get(model, index)`, `index` = the row's
/// [`Row::index`] (e.g. `i` of `q[i]`, so that one function serves an
/// array of variables).
pub type Getter<M, T> = fn(&mut M, usize) -> Result<T, ModelError>;
/// Writes it: `set(model, index, value)`. Values reaching a setter are
/// finite (Real) and the variable may be set in the current state; the
/// setter checks physical validity.
pub type Setter<M, T> = fn(&mut M, usize, T) -> Result<(), ModelError>;
/// Writes a String variable.
pub type StrSetter<M> = fn(&mut M, usize, &str) -> Result<(), ModelError>;

/// How the layer reads and writes one variable.
pub enum Access<M> {
    /// The start value of the description, always (constants).
    Start,
    Real(Getter<M, f64>, Option<Setter<M, f64>>),
    Integer(Getter<M, i32>, Option<Setter<M, i32>>),
    Boolean(Getter<M, bool>, Option<Setter<M, bool>>),
    String(Getter<M, String>, Option<StrSetter<M>>),
}

// fn pointers are Copy whatever M is: no `M: Clone` bound as derive would add.
impl<M> Clone for Access<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Access<M> {}

impl<M> Access<M> {
    /// The FMI type this access reads (`None` for [`Access::Start`]).
    pub fn var_type(&self) -> Option<VarType> {
        Some(match self {
            Access::Start => return None,
            Access::Real(..) => VarType::Real,
            Access::Integer(..) => VarType::Integer,
            Access::Boolean(..) => VarType::Boolean,
            Access::String(..) => VarType::String,
        })
    }
    /// Whether the row has a setter.
    pub fn settable(&self) -> bool {
        match self {
            Access::Start => false,
            Access::Real(_, s) => s.is_some(),
            Access::Integer(_, s) => s.is_some(),
            Access::Boolean(_, s) => s.is_some(),
            Access::String(_, s) => s.is_some(),
        }
    }
}

/// One row: the description, the index passed to the accessors, the access.
pub struct Row<M> {
    pub index: usize,
    pub access: Access<M>,
}

impl<M> Clone for Row<M> {
    fn clone(&self) -> Self {
        Row { index: self.index, access: self.access }
    }
}

/// The variables of a model (in [`ModelInfo::variables`], in table order)
/// with their accessors, and the rest of what modelDescription.xml says.
pub struct VariableTable<M> {
    info: ModelInfo,
    rows: Vec<Row<M>>,
    /// (type, value reference) → row.
    index: HashMap<(VarType, u32), usize>,
}

impl<M> Clone for VariableTable<M> {
    fn clone(&self) -> Self {
        VariableTable { info: self.info.clone(), rows: self.rows.clone(), index: self.index.clone() }
    }
}

impl<M> VariableTable<M> {
    /// A table with the header `info` (its `variables` are replaced by the
    /// rows pushed from here on).
    pub fn new(mut info: ModelInfo) -> Self {
        info.variables.clear();
        VariableTable { info, rows: Vec::new(), index: HashMap::new() }
    }

    /// Append a row; returns the description for further attributes.
    /// Panics if the access does not read the variable's type or the value
    /// reference is already taken for that type: both are programming errors
    /// of the table, caught by every test that builds it.
    pub fn push(&mut self, var: Variable, index: usize, access: Access<M>) -> &mut Variable {
        let ty = var.var_type();
        if let Some(t) = access.var_type() {
            assert_eq!(
                t,
                ty,
                "variable '{}': the accessor reads {} but the variable is {}",
                var.name,
                t.name(),
                ty.name()
            );
        } else {
            assert!(var.kind.has_start(), "variable '{}': Access::Start needs a start value", var.name);
        }
        let prev = self.index.insert((ty, var.vr), self.rows.len());
        assert!(prev.is_none(), "variable '{}': value reference {} is taken", var.name, var.vr);
        self.rows.push(Row { index, access });
        self.info.variables.push(var);
        self.info.variables.last_mut().unwrap()
    }

    /// Everything modelDescription.xml says (the variables in table order).
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }
    /// The header, for setting structure, units and flags after the rows.
    pub fn info_mut(&mut self) -> &mut ModelInfo {
        &mut self.info
    }

    /// Row number of the variable of that type and value reference.
    pub fn position(&self, ty: VarType, vr: u32) -> Option<usize> {
        self.index.get(&(ty, vr)).copied()
    }
    /// The description and row at a position.
    pub fn row(&self, pos: usize) -> (&Variable, &Row<M>) {
        (&self.info.variables[pos], &self.rows[pos])
    }
    pub fn len(&self) -> usize {
        self.rows.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
    /// The variable of that type and value reference.
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&Variable> {
        self.position(ty, vr).map(|p| &self.info.variables[p])
    }
    /// The nominal of a Real variable (1 where none is given).
    pub fn nominal(&self, vr: u32) -> f64 {
        match self.variable(VarType::Real, vr).map(|v| &v.kind) {
            Some(VarKind::Real { nominal: Some(n), .. }) => *n,
            _ => 1.0,
        }
    }
}

/// A Real variable with the FMI 2.0 default `initial`.
pub fn real(name: &str, vr: u32, causality: Causality, variability: Variability) -> Variable {
    Variable {
        name: name.into(),
        vr,
        kind: VarKind::Real { start: None, unit: None, display_unit: None, nominal: None },
        causality,
        variability,
        initial: None,
        description: String::new(),
        derivative: None,
    }
}

/// An Integer variable.
pub fn integer(name: &str, vr: u32, causality: Causality, variability: Variability) -> Variable {
    Variable { kind: VarKind::Integer { start: None }, ..real(name, vr, causality, variability) }
}

/// A Boolean variable.
pub fn boolean(name: &str, vr: u32, causality: Causality, variability: Variability) -> Variable {
    Variable { kind: VarKind::Boolean { start: None }, ..real(name, vr, causality, variability) }
}

/// A String variable.
pub fn string(name: &str, vr: u32, causality: Causality, variability: Variability) -> Variable {
    Variable { kind: VarKind::String { start: None }, ..real(name, vr, causality, variability) }
}

/// Builder-style attributes of a [`Variable`].
impl Variable {
    pub fn describe(&mut self, text: impl Into<String>) -> &mut Self {
        self.description = text.into();
        self
    }
    /// Unit of a Real (ignored for other types).
    pub fn unit(&mut self, u: &str) -> &mut Self {
        if let VarKind::Real { unit, .. } = &mut self.kind {
            *unit = (!u.is_empty()).then(|| u.to_string());
        }
        self
    }
    pub fn display_unit(&mut self, u: &str) -> &mut Self {
        if let VarKind::Real { display_unit, .. } = &mut self.kind {
            *display_unit = Some(u.to_string());
        }
        self
    }
    /// Nominal of a Real (ignored for other types).
    pub fn nominal(&mut self, n: f64) -> &mut Self {
        if let VarKind::Real { nominal, .. } = &mut self.kind {
            *nominal = Some(n);
        }
        self
    }
    pub fn start_real(&mut self, v: f64) -> &mut Self {
        if let VarKind::Real { start, .. } = &mut self.kind {
            *start = Some(v);
        }
        self
    }
    pub fn start_integer(&mut self, v: i32) -> &mut Self {
        if let VarKind::Integer { start } = &mut self.kind {
            *start = Some(v);
        }
        self
    }
    pub fn start_boolean(&mut self, v: bool) -> &mut Self {
        if let VarKind::Boolean { start } = &mut self.kind {
            *start = Some(v);
        }
        self
    }
    pub fn start_string(&mut self, v: &str) -> &mut Self {
        if let VarKind::String { start } = &mut self.kind {
            *start = Some(v.to_string());
        }
        self
    }
    pub fn initial(&mut self, i: Initial) -> &mut Self {
        self.initial = Some(i);
        self
    }
    /// This Real is the time derivative of the Real with value reference `of`.
    pub fn derivative_of(&mut self, of: u32) -> &mut Self {
        self.derivative = Some(of);
        self
    }
}

/// A dependency list entry (`depends_on: None` = on every known).
pub fn depends(vr: u32, on: Option<Vec<u32>>) -> Dependency {
    Dependency { vr, depends_on: on }
}

/// The accessor, row index and description of a variable.
fn lookup<M: crate::FmuModel>(m: &M, ty: VarType, vr: u32) -> Result<(Access<M>, usize, &Variable), String> {
    let t = m.table();
    let pos = t.position(ty, vr).ok_or_else(|| format!("no {} variable has value reference {vr}", ty.name()))?;
    let (var, row) = t.row(pos);
    Ok((row.access, row.index, var))
}

fn no_value(ty: VarType, vr: u32) -> String {
    format!("{} variable {vr} has neither an accessor nor a start value", ty.name())
}

fn no_setter(ty: VarType, vr: u32) -> String {
    format!("{} variable {vr} has no setter in the model's table", ty.name())
}

/// Read a variable through the table: its getter, or the start value of a
/// constant. The one dispatch that `fmi2Get*` and tools driving a model
/// directly share (the layer adds its checks of state and finiteness).
pub fn read_real<M: crate::FmuModel>(m: &mut M, vr: u32) -> Result<f64, ModelError> {
    let (acc, idx, var) = lookup(m, VarType::Real, vr)?;
    let start = if let VarKind::Real { start, .. } = var.kind { start } else { None };
    match acc {
        Access::Real(get, _) => get(m, idx),
        _ => start.ok_or_else(|| no_value(VarType::Real, vr).into()),
    }
}

pub fn read_integer<M: crate::FmuModel>(m: &mut M, vr: u32) -> Result<i32, ModelError> {
    let (acc, idx, var) = lookup(m, VarType::Integer, vr)?;
    let start = if let VarKind::Integer { start } = var.kind { start } else { None };
    match acc {
        Access::Integer(get, _) => get(m, idx),
        _ => start.ok_or_else(|| no_value(VarType::Integer, vr).into()),
    }
}

pub fn read_boolean<M: crate::FmuModel>(m: &mut M, vr: u32) -> Result<bool, ModelError> {
    let (acc, idx, var) = lookup(m, VarType::Boolean, vr)?;
    let start = if let VarKind::Boolean { start } = var.kind { start } else { None };
    match acc {
        Access::Boolean(get, _) => get(m, idx),
        _ => start.ok_or_else(|| no_value(VarType::Boolean, vr).into()),
    }
}

pub fn read_string<M: crate::FmuModel>(m: &mut M, vr: u32) -> Result<String, ModelError> {
    let (acc, idx, var) = lookup(m, VarType::String, vr)?;
    let start = if let VarKind::String { start } = &var.kind { start.clone() } else { None };
    match acc {
        Access::String(get, _) => get(m, idx),
        _ => start.ok_or_else(|| no_value(VarType::String, vr).into()),
    }
}

/// Whether the variable has a setter.
pub fn has_setter<M: crate::FmuModel>(m: &M, ty: VarType, vr: u32) -> bool {
    lookup(m, ty, vr).is_ok_and(|(acc, _, _)| acc.settable())
}

/// Write a variable through its setter (the layer checks state,
/// settability and finiteness first).
pub fn write_real<M: crate::FmuModel>(m: &mut M, vr: u32, value: f64) -> Result<(), ModelError> {
    match lookup(m, VarType::Real, vr)? {
        (Access::Real(_, Some(set)), idx, _) => set(m, idx, value),
        _ => Err(no_setter(VarType::Real, vr).into()),
    }
}

pub fn write_integer<M: crate::FmuModel>(m: &mut M, vr: u32, value: i32) -> Result<(), ModelError> {
    match lookup(m, VarType::Integer, vr)? {
        (Access::Integer(_, Some(set)), idx, _) => set(m, idx, value),
        _ => Err(no_setter(VarType::Integer, vr).into()),
    }
}

pub fn write_boolean<M: crate::FmuModel>(m: &mut M, vr: u32, value: bool) -> Result<(), ModelError> {
    match lookup(m, VarType::Boolean, vr)? {
        (Access::Boolean(_, Some(set)), idx, _) => set(m, idx, value),
        _ => Err(no_setter(VarType::Boolean, vr).into()),
    }
}

pub fn write_string<M: crate::FmuModel>(m: &mut M, vr: u32, value: &str) -> Result<(), ModelError> {
    match lookup(m, VarType::String, vr)? {
        (Access::String(_, Some(set)), idx, _) => set(m, idx, value),
        _ => Err(no_setter(VarType::String, vr).into()),
    }
}
