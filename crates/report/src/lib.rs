//! consor's pictures: drawings of scenes (containers as bins, the table, correct and
//! wrong placements of a prediction) and the figures of the report (line charts, box
//! plots, t-SNE scatter plots), each written as SVG and PNG with `plotters`.
//!
//! PNG text is rendered with the DejaVu Sans font shipped in `assets/` (its licence
//! beside it), so pictures look the same on every machine, fonts installed or not.

mod charts;
mod scene_drawing;

pub use charts::{BoxPlot, LineChart, Scatter, Series};
pub use scene_drawing::{Mark, SceneDrawing};

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use thiserror::Error;

/// The font of PNG text.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// The family name figures ask for.
pub(crate) const FAMILY: &str = "sans-serif";

/// What can go wrong when drawing.
#[derive(Debug, Error)]
pub enum ReportError {
    /// Plotters failed to draw or encode.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A figure has nothing to show.
    #[error("{0}")]
    Empty(String),
}

/// Something that can be drawn on any plotters backend.
pub trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws onto `area`.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The files a figure was written to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureFiles {
    /// The SVG file.
    pub svg: PathBuf,
    /// The PNG file.
    pub png: PathBuf,
}

fn register_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The shipped font is a valid TrueType file; a failure would only make PNG text
        // fall back to nothing, never stop the program.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
        let _ = plotters::style::register_font(FAMILY, FontStyle::Bold, FONT);
    });
}

/// Writes `figure` as `stem.svg` and `stem.png`.
pub fn save(figure: &impl Figure, stem: &Path) -> Result<FigureFiles, ReportError> {
    register_font();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    save_svg(figure, &svg)?;
    save_png(figure, &png)?;
    Ok(FigureFiles { svg, png })
}

/// Writes `figure` as an SVG file.
pub fn save_svg(figure: &impl Figure, path: &Path) -> Result<(), ReportError> {
    render(
        SVGBackend::new(path, figure.size()).into_drawing_area(),
        figure,
        path,
    )
}

/// `figure` as SVG text (for sending rather than saving).
pub fn svg_string(figure: &impl Figure) -> Result<String, ReportError> {
    let mut out = String::new();
    render(
        SVGBackend::with_string(&mut out, figure.size()).into_drawing_area(),
        figure,
        Path::new("<svg>"),
    )?;
    Ok(out)
}

/// Writes `figure` as a PNG file.
pub fn save_png(figure: &impl Figure, path: &Path) -> Result<(), ReportError> {
    register_font();
    let (width, height) = figure.size();
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    render(
        BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area(),
        figure,
        path,
    )?;
    let err = |e: png::EncodingError| ReportError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(|e| err(e.into()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(err)?;
    writer.write_image_data(&pixels).map_err(err)?;
    writer.finish().map_err(err)
}

/// Draws `figure` on a white `root` and writes it out.
fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &impl Figure,
    path: &Path,
) -> Result<(), ReportError> {
    let err = |message: String| ReportError::Draw {
        path: path.to_path_buf(),
        message,
    };
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    figure.draw(&root).map_err(err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// A colour per group (containers, methods), distinguishable and printable.
pub fn colour(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    P[i % P.len()]
}
