//! A scene drawn as the paper draws it: containers as open bins holding their objects,
//! the table below, and for a prediction the placements coloured by correctness.

use crate::{Figure, FAMILY};
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::sed::container_matching;
use consor_scene::{KeyStyle, NamedScene, Scene};
use plotters::coord::Shift;
use plotters::prelude::*;

/// How an object is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Already where it was.
    Plain,
    /// Placed by the method into the container the goal has it in.
    Correct,
    /// Placed by the method where the goal does not have it.
    Wrong,
    /// Placed by the method, no goal known (an arrangement of a home).
    Placed,
}

/// A scene ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneDrawing {
    /// Caption above the drawing.
    pub title: String,
    /// Per container, its objects (bottom first) with their marks.
    pub containers: Vec<Vec<(String, Mark)>>,
    /// Per container, the caption under its bin ("container 1", "top drawer").
    pub labels: Vec<String>,
    /// Objects on the table.
    pub table: Vec<(String, Mark)>,
}

fn numbered(k: usize) -> Vec<String> {
    (1..=k).map(|c| format!("container {c}")).collect()
}

impl SceneDrawing {
    /// A scene with free-text names, its receptacles captioned with their names
    /// (numbered receptacles as "container N").
    pub fn of_named(scene: &NamedScene, title: &str) -> Self {
        let plain = |o: &String| (o.clone(), Mark::Plain);
        let labels = match scene.key_style() {
            KeyStyle::Numbered => numbered(scene.receptacles().len()),
            KeyStyle::Named => scene.receptacles().iter().map(|r| r.name.clone()).collect(),
        };
        SceneDrawing {
            title: title.to_string(),
            containers: scene
                .receptacles()
                .iter()
                .map(|r| r.objects.iter().map(plain).collect())
                .collect(),
            labels,
            table: scene.table().iter().map(plain).collect(),
        }
    }

    /// An arrangement of `initial` (`consor arrange --json`): the objects it placed in
    /// blue, those already there plain.
    pub fn arranged(initial: &NamedScene, arranged: &NamedScene, title: &str) -> Self {
        let mut drawing = SceneDrawing::of_named(arranged, title);
        for (objects, before) in drawing.containers.iter_mut().zip(initial.receptacles()) {
            let mut already: Vec<&String> = before.objects.iter().collect();
            for (name, mark) in objects.iter_mut() {
                match already.iter().position(|o| *o == name) {
                    Some(i) => {
                        already.swap_remove(i);
                    }
                    None => *mark = Mark::Placed,
                }
            }
        }
        drawing
    }

    /// A scene with every object plain.
    pub fn of(knowledge: &Knowledge, scene: &Scene, title: &str) -> Self {
        let name = |o: &ObjectId| (knowledge.name(*o).to_string(), Mark::Plain);
        SceneDrawing {
            title: title.to_string(),
            labels: numbered(scene.num_containers()),
            containers: scene
                .containers()
                .iter()
                .map(|c| c.iter().map(name).collect())
                .collect(),
            table: scene.table().iter().map(name).collect(),
        }
    }

    /// A prediction made from `initial`, marked against `goal`: objects that were on
    /// the table in `initial` are green where the goal (containers matched as the scene
    /// edit distance matches them) has them, red elsewhere.
    pub fn prediction(
        knowledge: &Knowledge,
        initial: &Scene,
        prediction: &Scene,
        goal: &Scene,
        title: &str,
    ) -> Self {
        let k = prediction.num_containers();
        let matching = if goal.num_containers() == k {
            container_matching(prediction.containers(), goal.containers())
        } else {
            (0..k).collect()
        };
        let containers = (0..k)
            .map(|c| {
                let mut already: Vec<ObjectId> =
                    initial.containers().get(c).cloned().unwrap_or_default();
                let mut room: Vec<ObjectId> = goal
                    .containers()
                    .get(matching[c])
                    .cloned()
                    .unwrap_or_default();
                prediction.containers()[c]
                    .iter()
                    .map(|o| {
                        let in_goal = room
                            .iter()
                            .position(|x| x == o)
                            .map(|i| room.swap_remove(i));
                        let mark = if let Some(i) = already.iter().position(|x| x == o) {
                            already.swap_remove(i);
                            Mark::Plain
                        } else if in_goal.is_some() {
                            Mark::Correct
                        } else {
                            Mark::Wrong
                        };
                        (knowledge.name(*o).to_string(), mark)
                    })
                    .collect()
            })
            .collect();
        SceneDrawing {
            title: title.to_string(),
            labels: numbered(k),
            containers,
            table: prediction
                .table()
                .iter()
                .map(|o| (knowledge.name(*o).to_string(), Mark::Wrong))
                .collect(),
        }
    }

    fn rows(&self) -> usize {
        self.containers
            .iter()
            .map(Vec::len)
            .max()
            .unwrap_or(0)
            .max(3)
    }
}

const BIN_W: i32 = 150;
const GAP: i32 = 20;
const LINE: i32 = 18;

fn style(mark: Mark) -> RGBColor {
    match mark {
        Mark::Plain => RGBColor(30, 30, 30),
        Mark::Correct => RGBColor(0, 140, 40),
        Mark::Wrong => RGBColor(200, 0, 0),
        Mark::Placed => RGBColor(20, 90, 200),
    }
}

impl Figure for SceneDrawing {
    fn size(&self) -> (u32, u32) {
        let k = self.containers.len().max(1) as i32;
        let w = (k * (BIN_W + GAP) + GAP).max(360);
        let table_rows = (self.table.len() as i32 + 2) / 3;
        let h = 40 + self.rows() as i32 * LINE + 40 + 30 + table_rows.max(1) * LINE + 20;
        (w as u32, h as u32)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (w, _) = self.size();
        let title = TextStyle::from((FAMILY, 16).into_font()).color(&BLACK);
        area.draw_text(&self.title, &title, (GAP, 10)).map_err(e)?;
        let top = 36;
        let bottom = top + self.rows() as i32 * LINE + 12;
        let bin = ShapeStyle::from(&RGBColor(90, 90, 90)).stroke_width(2);
        for (c, objects) in self.containers.iter().enumerate() {
            let x0 = GAP + c as i32 * (BIN_W + GAP);
            let x1 = x0 + BIN_W;
            area.draw(&PathElement::new(
                vec![(x0, top), (x0, bottom), (x1, bottom), (x1, top)],
                bin,
            ))
            .map_err(e)?;
            for (i, (name, mark)) in objects.iter().enumerate() {
                let y = bottom - 8 - (i as i32 + 1) * LINE;
                let prefix = if *mark == Mark::Plain { "" } else { "+" };
                let colour = style(*mark);
                let t = TextStyle::from((FAMILY, 13).into_font()).color(&colour);
                area.draw_text(&format!("{prefix}{name}"), &t, (x0 + 8, y + 3))
                    .map_err(e)?;
            }
            let label = TextStyle::from((FAMILY, 12).into_font()).color(&RGBColor(90, 90, 90));
            area.draw_text(
                &self
                    .labels
                    .get(c)
                    .cloned()
                    .unwrap_or_else(|| format!("container {}", c + 1)),
                &label,
                (x0 + 8, bottom + 6),
            )
            .map_err(e)?;
        }
        let ty = bottom + 30;
        area.draw(&Rectangle::new(
            [(GAP / 2, ty), (w as i32 - GAP / 2, ty + 4)],
            RGBColor(160, 120, 80).filled(),
        ))
        .map_err(e)?;
        let label = TextStyle::from((FAMILY, 12).into_font()).color(&RGBColor(90, 90, 90));
        if self.table.is_empty() {
            area.draw_text("table: empty", &label, (GAP, ty + 10))
                .map_err(e)?;
        }
        for (i, (name, mark)) in self.table.iter().enumerate() {
            let col = (i % 3) as i32;
            let row = (i / 3) as i32;
            let colour = style(*mark);
            let t = TextStyle::from((FAMILY, 13).into_font()).color(&colour);
            area.draw_text(
                &format!("table: {name}"),
                &t,
                (GAP + col * ((w as i32 - 2 * GAP) / 3), ty + 10 + row * LINE),
            )
            .map_err(e)?;
        }
        Ok(())
    }
}
