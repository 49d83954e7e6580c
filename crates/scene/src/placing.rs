//! One interface for every method that puts a named scene's table objects away: the
//! evidence placement, the open network and the no-learning baselines each implement
//! [`PlaceScene`] and answer with one [`Choice`] per table object.

use crate::NamedScene;

/// What a method's scores are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Score {
    /// The probability that the receptacle is right (calibrated where the method says
    /// so).
    Probability,
    /// A similarity (cosine, or a sum of weighted cosines): larger is better, but it is
    /// no probability.
    Similarity,
}

/// Where one table object goes.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Index of the receptacle in [`NamedScene::receptacles`].
    pub receptacle: usize,
    /// Its probability or similarity ([`PlaceScene::score`]).
    pub score: f64,
    /// The next best receptacle and its score (`None` with one receptacle).
    pub runner_up: Option<(usize, f64)>,
    /// The placed object behind the choice, when the method names one.
    pub because: Option<String>,
}

/// A method that places every table object of a named scene.
pub trait PlaceScene {
    /// Why a scene could not be placed.
    type Error;

    /// What its scores are.
    fn score(&self) -> Score;

    /// Each table object's choice, in table order.
    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, Self::Error>;
}

/// A method boxed with its errors turned into `E`: how callers that choose a method at
/// run time hold any of them.
pub type BoxedPlacer<'a, E> = Box<dyn PlaceScene<Error = E> + Send + Sync + 'a>;

/// `placer` boxed, its errors turned into `E`.
pub fn boxed<'a, P, E>(placer: P) -> BoxedPlacer<'a, E>
where
    P: PlaceScene + Send + Sync + 'a,
    E: From<P::Error> + 'a,
{
    Box::new(ErrInto(placer, std::marker::PhantomData))
}

struct ErrInto<P, E>(P, std::marker::PhantomData<fn() -> E>);

impl<P: PlaceScene, E: From<P::Error>> PlaceScene for ErrInto<P, E> {
    type Error = E;

    fn score(&self) -> Score {
        self.0.score()
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, E> {
        self.0.place(scene).map_err(E::from)
    }
}
