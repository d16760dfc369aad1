//! What an FMU of a scene exposes of its model, known from the scene alone: the inputs (names
//! and what each drives, in the model's order) and the outputs. The model is built with the
//! same input table, so the FMU's variable table can be made without building the model (the
//! packager does so for a model too large for its machine).

use super::{InputKind, Quantity};
use crate::scene::{ConstraintSpec, LoadSpec, Scene, SceneError};

/// The inputs and outputs of a scene's model.
#[derive(Clone, Debug, PartialEq)]
pub struct Interface {
    /// Input names, in the model's order.
    pub inputs: Vec<String>,
    /// What each input drives.
    pub input_kinds: Vec<InputKind>,
    /// Output names and quantities, in the scene's order.
    pub outputs: Vec<(String, Quantity)>,
}

impl Interface {
    /// The interface of a validated scene; an input that drives two kinds of quantity or has
    /// an empty name is refused naming the field.
    pub fn of(scene: &Scene) -> Result<Interface, SceneError> {
        let t = InputTable::of_scene(scene)?;
        let outputs = scene.outputs.iter().map(|o| (o.name.clone(), Quantity::from(o.quantity))).collect();
        Ok(Interface { inputs: t.names, input_kinds: t.kinds, outputs })
    }
}

/// The model's inputs (FMU inputs) in the order the scene first names them, each driving one
/// kind of quantity.
#[derive(Default)]
pub(super) struct InputTable {
    pub(super) names: Vec<String>,
    pub(super) kinds: Vec<InputKind>,
}

impl InputTable {
    /// The index of input `name` (registered on first use); `path` is the scene field.
    pub(super) fn index(
        &mut self,
        name: &Option<String>,
        kind: InputKind,
        path: &str,
    ) -> Result<Option<usize>, SceneError> {
        let Some(n) = name else { return Ok(None) };
        match self.names.iter().position(|x| x == n) {
            Some(i) if self.kinds[i] == kind => Ok(Some(i)),
            Some(i) => Err(SceneError::new(
                path,
                format!("input '{n}' already drives a {:?}; an input drives one kind of quantity", self.kinds[i]),
            )),
            None => {
                if n.trim().is_empty() {
                    return Err(SceneError::new(path, "an empty input name is not allowed"));
                }
                self.names.push(n.clone());
                self.kinds.push(kind);
                Ok(Some(self.names.len() - 1))
            }
        }
    }

    /// Indices of three optional component inputs.
    pub(super) fn index3(
        &mut self,
        names: &Option<[Option<String>; 3]>,
        kind: InputKind,
        path: &str,
    ) -> Result<[Option<usize>; 3], SceneError> {
        let v = names.clone().unwrap_or([None, None, None]);
        Ok([self.index(&v[0], kind, path)?, self.index(&v[1], kind, path)?, self.index(&v[2], kind, path)?])
    }
}

impl InputTable {
    /// The inputs of a scene in the order the model meets them: the prescribed motions'
    /// translation and angle inputs, constraint by constraint, then the loads' inputs.
    pub(super) fn of_scene(scene: &Scene) -> Result<InputTable, SceneError> {
        let mut t = InputTable::default();
        for (i, c) in scene.constraints.iter().enumerate() {
            if let ConstraintSpec::PrescribedMotion { translation_inputs, angle_input, .. } = c {
                let path = format!("constraints.{i}.prescribed_motion");
                t.index3(translation_inputs, InputKind::Translation, &format!("{path}.translation_inputs"))?;
                t.index(angle_input, InputKind::Angle, &format!("{path}.angle_input"))?;
            }
        }
        for (i, l) in scene.loads.iter().enumerate() {
            match l {
                LoadSpec::NodalForce { inputs, .. } => {
                    t.index3(inputs, InputKind::Force, &format!("loads.{i}.nodal_force.inputs"))?;
                }
                LoadSpec::NodalMoment { inputs, .. } => {
                    t.index3(inputs, InputKind::Moment, &format!("loads.{i}.nodal_moment.inputs"))?;
                }
                _ => {}
            }
        }
        Ok(t)
    }
}
