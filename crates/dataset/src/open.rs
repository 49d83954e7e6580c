//! Synthetic scenes over a broad vocabulary, for training an open-vocabulary model.
//!
//! The benchmark generator ([`crate::generate`]) knows 67 objects and four rules. These
//! scenes draw thousands of WordNet noun lemmas (artifacts, foods, plants under
//! household roots such as `kitchen_utensil.n.01` or `edible_fruit.n.01`) and organize
//! them by rules of several kinds and granularities:
//!
//! - **category**: the receptacles are sibling WordNet categories under a parent chosen
//!   at any depth (fruit vs vegetables, or spoons vs forks);
//! - **broad category**: whole household roots (foods vs tools vs clothes);
//! - **attribute**: a colour or material word decides (`red mug` with `red sock`),
//!   whatever the noun;
//! - **category with distracting modifiers**: the same words appear but the category
//!   decides, so only the placed objects tell which rule holds;
//! - **benchmark**: the ConSOR generator's scenes (class, utility, affordance, one of
//!   everything), with named receptacles;
//! - **housekeep**: Housekeep's crowd votes (MIT) for the categories outside its
//!   validation episodes, where a receptacle's name must carry the decision.
//!
//! Receptacle names are generic (`top drawer`), named after their category
//! (`fruit bin`), or, now and then, misleading (two names swapped), as in people's
//! homes. Nothing here encodes a threshold of the benchmark generator beyond its own
//! scenes.

use crate::{generate, DatasetConfig, DatasetError, SplitName};
use consor_knowledge::Knowledge;
use consor_knowledge::Lexicon;
use consor_scene::{NamedScene, Receptacle};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::{HashMap, HashSet};

/// The rule that organized a synthetic scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OpenRule {
    /// Sibling WordNet categories under one parent.
    Category,
    /// Whole household roots.
    BroadCategory,
    /// A colour or material word.
    Attribute,
    /// Categories, with colour or material words that do not matter.
    DistractingModifiers,
    /// A ConSOR benchmark scene.
    Benchmark,
    /// Housekeep crowd votes.
    Housekeep,
}

impl OpenRule {
    /// Every rule.
    pub const ALL: [OpenRule; 6] = [
        OpenRule::Category,
        OpenRule::BroadCategory,
        OpenRule::Attribute,
        OpenRule::DistractingModifiers,
        OpenRule::Benchmark,
        OpenRule::Housekeep,
    ];

    /// Its name in output and scene ids.
    pub fn name(self) -> &'static str {
        match self {
            OpenRule::Category => "category",
            OpenRule::BroadCategory => "broad-category",
            OpenRule::Attribute => "attribute",
            OpenRule::DistractingModifiers => "distracting-modifiers",
            OpenRule::Benchmark => "benchmark",
            OpenRule::Housekeep => "housekeep",
        }
    }

    /// Share of the generated scenes.
    fn share(self) -> f64 {
        match self {
            OpenRule::Category => 0.35,
            OpenRule::BroadCategory => 0.05,
            OpenRule::Attribute => 0.15,
            OpenRule::DistractingModifiers => 0.1,
            OpenRule::Benchmark => 0.2,
            OpenRule::Housekeep => 0.15,
        }
    }
}

/// One synthetic scene with its answer.
#[derive(Debug, Clone)]
pub struct OpenScene {
    /// `rule-index`, e.g. `attribute-17`.
    pub id: String,
    /// The rule that made it.
    pub rule: OpenRule,
    /// The partially arranged scene.
    pub scene: NamedScene,
    /// Per table object (in table order), every receptacle index that is right.
    pub answers: Vec<Vec<usize>>,
}

/// Settings of the broad-vocabulary generator.
#[derive(Debug, Clone, Copy)]
pub struct OpenConfig {
    /// Seed of every random choice.
    pub seed: u64,
    /// Scenes to make.
    pub scenes: usize,
}

/// Household roots whose lemmas are drawn (synsets missing from WordNet are skipped).
const ROOTS: &[&str] = &[
    "kitchen_utensil.n.01",
    "cutlery.n.02",
    "crockery.n.01",
    "tableware.n.01",
    "container.n.01",
    "hand_tool.n.01",
    "garden_tool.n.01",
    "power_tool.n.01",
    "clothing.n.01",
    "footwear.n.02",
    "headdress.n.01",
    "toiletry.n.01",
    "cosmetic.n.01",
    "cleaning_implement.n.01",
    "writing_implement.n.01",
    "stationery.n.01",
    "sports_equipment.n.01",
    "game_equipment.n.01",
    "musical_instrument.n.01",
    "jewelry.n.01",
    "bedclothes.n.01",
    "linen.n.02",
    "towel.n.01",
    "medicine.n.02",
    "electronic_device.n.01",
    "home_appliance.n.01",
    "lamp.n.01",
    "fastener.n.02",
    "brush.n.02",
    "edible_fruit.n.01",
    "vegetable.n.01",
    "dairy_product.n.01",
    "baked_goods.n.01",
    "bread.n.01",
    "cheese.n.01",
    "meat.n.01",
    "seafood.n.01",
    "beverage.n.01",
    "juice.n.01",
    "condiment.n.01",
    "sauce.n.01",
    "spice.n.02",
    "herb.n.02",
    "dessert.n.01",
    "candy.n.01",
    "snack_food.n.01",
    "cereal.n.03",
    "pasta.n.02",
    "nut.n.01",
    "flower.n.01",
    "houseplant.n.01",
    "detergent.n.01",
    "battery.n.02",
];

/// Levels below a root whose names are drawn.
const MAX_DEPTH: usize = 3;

/// Lexicographer files whose lemmas are objects one can put away.
const OBJECT_FILES: &[&str] = &["noun.artifact", "noun.food", "noun.plant"];

const COLOURS: &[&str] = &[
    "red", "blue", "green", "yellow", "black", "white", "pink", "purple", "orange", "grey", "brown",
];
const MATERIALS: &[&str] = &[
    "wooden", "plastic", "metal", "glass", "ceramic", "paper", "cotton", "leather", "wool",
    "silver",
];
const GENERIC_RECEPTACLES: &[&str] = &[
    "top drawer",
    "middle drawer",
    "bottom drawer",
    "left shelf",
    "right shelf",
    "top shelf",
    "bottom shelf",
    "upper cabinet",
    "lower cabinet",
    "bin",
    "basket",
    "box",
    "crate",
    "tray",
    "bowl",
    "cupboard",
    "rack",
    "caddy",
    "tote",
    "chest",
    "cubby",
    "pantry shelf",
    "closet shelf",
    "hamper",
    "bag",
    "jar",
    "organizer",
    "left bin",
    "right bin",
    "blue box",
    "small box",
    "big basket",
];
const CONTAINER_WORDS: &[&str] = &["bin", "drawer", "shelf", "basket", "box", "cabinet"];

const VAL_CATEGORIES: &str = include_str!("../../../data/housekeep-val-categories.txt");

/// Housekeep categories that its validation episodes never name, with their accepted
/// `room|receptacle` places (at least 6 of 10 votes, as the episodes' answers).
struct HousekeepPlaces {
    places: Vec<String>,
    accepted: Vec<(String, Vec<usize>)>,
}

impl HousekeepPlaces {
    fn builtin() -> Result<HousekeepPlaces, DatasetError> {
        let raw = consor_knowledge::receptacle_affinity::HousekeepVotes::builtin()
            .map_err(|e| DatasetError::Config(e.to_string()))?;
        let held_out: HashSet<&str> = VAL_CATEGORIES.lines().map(str::trim).collect();
        let index: HashMap<&str, usize> = raw
            .room_receptacles
            .iter()
            .enumerate()
            .map(|(i, p)| (p.as_str(), i))
            .collect();
        let accepted = raw
            .votes
            .iter()
            .filter(|(c, _)| !held_out.contains(c.as_str()))
            .map(|(c, v)| {
                let places = v
                    .iter()
                    .filter(|(_, n)| **n >= 6)
                    .filter_map(|(p, _)| index.get(p.as_str()).copied())
                    .collect::<Vec<_>>();
                (c.clone(), places)
            })
            .filter(|(_, p)| !p.is_empty())
            .collect();
        Ok(HousekeepPlaces {
            places: raw.room_receptacles,
            accepted,
        })
    }
}

/// The WordNet side: display names per synset and per subtree.
struct Pools<'a> {
    lexicon: &'a Lexicon,
    /// Roots found, as synset indices.
    roots: Vec<usize>,
    /// Names of each synset's subtree (only synsets under a root).
    subtree: HashMap<usize, Vec<String>>,
    /// Per root, the synsets under it with at least two children of two or more names.
    parents: Vec<Vec<usize>>,
    children: HashMap<usize, Vec<usize>>,
}

fn display(lemma: &str) -> String {
    lemma.replace('_', " ")
}

fn good_lemma(lemma: &str) -> bool {
    (3..=20).contains(&lemma.len())
        && lemma.matches('_').count() <= 1
        && lemma
            .chars()
            .all(|c| c.is_ascii_lowercase() || c == '_' || c == '-')
}

impl<'a> Pools<'a> {
    fn new(lexicon: &'a Lexicon) -> Pools<'a> {
        let graph = lexicon.graph();
        let mut names_of: HashMap<usize, Vec<String>> = HashMap::new();
        for (lemma, senses) in lexicon.lemmas() {
            if let Some(&s) = senses.first() {
                if good_lemma(lemma) && OBJECT_FILES.contains(&lexicon.lexname(s)) {
                    names_of.entry(s).or_default().push(display(lemma));
                }
            }
        }
        // One name a synset (synonyms such as `matzo`/`matzoh` would be near twins):
        // the lemma the synset is named after when it is one, else the shortest.
        for (s, v) in names_of.iter_mut() {
            let own = display(graph.name(*s).split('.').next().unwrap_or_default());
            v.sort_by_key(|n| (n != &own, n.len(), n.clone()));
            v.truncate(1);
        }
        let mut all_children: HashMap<usize, Vec<usize>> = HashMap::new();
        for i in 0..graph.len() {
            for &p in graph.parents(i) {
                all_children.entry(p).or_default().push(i);
            }
        }
        let roots: Vec<usize> = ROOTS.iter().filter_map(|r| graph.index(r)).collect();
        let mut subtree: HashMap<usize, Vec<String>> = HashMap::new();
        let mut children: HashMap<usize, Vec<usize>> = HashMap::new();
        // Deep WordNet subtrees hold rare names (drug and cultivar names); a root's
        // names come from at most MAX_DEPTH levels below it.
        fn collect(
            s: usize,
            depth_left: usize,
            all_children: &HashMap<usize, Vec<usize>>,
            names_of: &HashMap<usize, Vec<String>>,
            subtree: &mut HashMap<usize, Vec<String>>,
            children: &mut HashMap<usize, Vec<usize>>,
        ) -> Vec<String> {
            if let Some(v) = subtree.get(&s) {
                return v.clone();
            }
            let mut names = names_of.get(&s).cloned().unwrap_or_default();
            let kids = if depth_left == 0 {
                Vec::new()
            } else {
                all_children.get(&s).cloned().unwrap_or_default()
            };
            for &c in &kids {
                names.extend(collect(
                    c,
                    depth_left - 1,
                    all_children,
                    names_of,
                    subtree,
                    children,
                ));
            }
            names.sort();
            names.dedup();
            children.insert(s, kids);
            subtree.insert(s, names.clone());
            names
        }
        for &r in &roots {
            collect(
                r,
                MAX_DEPTH,
                &all_children,
                &names_of,
                &mut subtree,
                &mut children,
            );
        }
        let parents = roots
            .iter()
            .map(|&r| {
                let mut out = Vec::new();
                let mut stack = vec![r];
                let mut seen = HashSet::new();
                while let Some(s) = stack.pop() {
                    if !seen.insert(s) {
                        continue;
                    }
                    let kids = &children[&s];
                    let rich = kids.iter().filter(|c| subtree[c].len() >= 2).count();
                    if rich >= 2 {
                        out.push(s);
                    }
                    stack.extend(kids.iter().copied());
                }
                out.sort_unstable();
                out
            })
            .collect();
        Pools {
            lexicon,
            roots,
            subtree,
            parents,
            children,
        }
    }

    /// A short display name for a category synset (`kitchen_utensil.n.01` → `kitchen utensil`).
    fn category_name(&self, s: usize) -> String {
        let name = self.lexicon.graph().name(s);
        display(name.split('.').next().unwrap_or(name))
    }
}

/// Groups of names (one per receptacle, placed first) and their category names.
struct Groups {
    placed: Vec<Vec<String>>,
    table: Vec<Vec<String>>,
    labels: Vec<String>,
}

/// Draws `placed` + `table` distinct names per group from `pools`, no name twice in a
/// scene; `None` when a pool runs dry.
fn draw_groups(
    rng: &mut ChaCha8Rng,
    pools: &[(&[String], String)],
    used: &mut HashSet<String>,
) -> Option<Groups> {
    let mut counts: HashMap<&String, usize> = HashMap::new();
    for (p, _) in pools {
        for n in p.iter() {
            *counts.entry(n).or_default() += 1;
        }
    }
    let mut groups = Groups {
        placed: Vec::new(),
        table: Vec::new(),
        labels: Vec::new(),
    };
    for (pool, label) in pools {
        let n_placed = rng.gen_range(1..=3);
        let n_table = rng.gen_range(0..=3);
        // A name that belongs to two of the chosen categories would be ambiguous.
        let mut choices: Vec<&String> = pool
            .iter()
            .filter(|n| counts[n] == 1 && !used.contains(*n))
            .collect();
        if choices.len() < n_placed + n_table.max(1) {
            return None;
        }
        choices.shuffle(rng);
        let picked: Vec<String> = choices[..n_placed + n_table]
            .iter()
            .map(|s| (*s).clone())
            .collect();
        used.extend(picked.iter().cloned());
        groups.placed.push(picked[..n_placed].to_vec());
        groups.table.push(picked[n_placed..].to_vec());
        groups.labels.push(label.clone());
    }
    if groups.table.iter().all(Vec::is_empty) {
        let g = rng.gen_range(0..groups.placed.len());
        let pool = pools[g].0;
        let extra = pool
            .iter()
            .find(|n| counts[n] == 1 && !used.contains(*n))?
            .clone();
        used.insert(extra.clone());
        groups.table[g].push(extra);
    }
    Some(groups)
}

/// Receptacle names for groups: generic, after their labels, or misleading.
fn receptacle_names(rng: &mut ChaCha8Rng, labels: &[String]) -> Vec<String> {
    let k = labels.len();
    let roll: f64 = rng.gen();
    if roll < 0.5 {
        let mut names: Vec<&str> = GENERIC_RECEPTACLES.to_vec();
        names.shuffle(rng);
        return names[..k].iter().map(|s| s.to_string()).collect();
    }
    let word = CONTAINER_WORDS[rng.gen_range(0..CONTAINER_WORDS.len())];
    let mut names: Vec<String> = labels.iter().map(|l| format!("{l} {word}")).collect();
    if roll > 0.9 && k >= 2 {
        names.swap(0, 1);
    }
    names
}

/// Builds the scene: each group's placed objects in its receptacle, table objects shuffled.
fn assemble(
    rng: &mut ChaCha8Rng,
    names: Vec<String>,
    placed: Vec<Vec<String>>,
    table: Vec<Vec<String>>,
) -> Option<(NamedScene, Vec<Vec<usize>>)> {
    let mut table_objects: Vec<(String, usize)> = table
        .into_iter()
        .enumerate()
        .flat_map(|(g, t)| t.into_iter().map(move |o| (o, g)))
        .collect();
    table_objects.shuffle(rng);
    let receptacles = names
        .into_iter()
        .zip(placed)
        .map(|(name, objects)| Receptacle { name, objects })
        .collect();
    let answers = table_objects.iter().map(|(_, g)| vec![*g]).collect();
    let scene = NamedScene::new(
        receptacles,
        table_objects.into_iter().map(|(o, _)| o).collect(),
    )
    .ok()?;
    Some((scene, answers))
}

/// The generator's state across scenes.
struct Generator<'a> {
    pools: Pools<'a>,
    /// Benchmark scenes with each table object's goal receptacle.
    benchmark: Vec<(NamedScene, Vec<usize>)>,
    housekeep: HousekeepPlaces,
}

impl Generator<'_> {
    fn category(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let r = rng.gen_range(0..self.pools.roots.len());
        let parents = &self.pools.parents[r];
        let parent = *parents.get(rng.gen_range(0..parents.len().max(1)))?;
        let mut kids: Vec<usize> = self.pools.children[&parent]
            .iter()
            .copied()
            .filter(|c| self.pools.subtree[c].len() >= 2)
            .collect();
        kids.shuffle(rng);
        let k = rng.gen_range(2..=kids.len().min(5));
        self.scene_of_categories(rng, &kids[..k])
    }

    /// One receptacle per category synset, each holding names from its subtree.
    fn scene_of_categories(
        &self,
        rng: &mut ChaCha8Rng,
        categories: &[usize],
    ) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let pools: Vec<(&[String], String)> = categories
            .iter()
            .map(|&c| {
                (
                    self.pools.subtree[&c].as_slice(),
                    self.pools.category_name(c),
                )
            })
            .collect();
        let groups = draw_groups(rng, &pools, &mut HashSet::new())?;
        let names = receptacle_names(rng, &groups.labels);
        assemble(rng, names, groups.placed, groups.table)
    }

    fn broad(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let mut roots = self.pools.roots.clone();
        roots.shuffle(rng);
        let k = rng.gen_range(2..=4);
        self.scene_of_categories(rng, &roots[..k])
    }

    fn modifiers(rng: &mut ChaCha8Rng) -> Vec<&'static str> {
        let mut words = if rng.gen_bool(0.6) {
            COLOURS.to_vec()
        } else {
            MATERIALS.to_vec()
        };
        words.shuffle(rng);
        words
    }

    fn attribute(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let words = Self::modifiers(rng);
        let k = rng.gen_range(2..=4);
        // Nouns from one or two roots, each modifier given nouns of every kind.
        let mut roots = self.pools.roots.clone();
        roots.shuffle(rng);
        let nouns: Vec<&String> = roots[..rng.gen_range(1..=2)]
            .iter()
            .flat_map(|r| self.pools.subtree[r].iter())
            .collect();
        if nouns.len() < 4 {
            return None;
        }
        let mut used = HashSet::new();
        let mut placed = Vec::new();
        let mut table = Vec::new();
        for w in &words[..k] {
            let (n_placed, n_table) = (rng.gen_range(1..=3), rng.gen_range(1..=3));
            let mut draw = |n: usize| -> Vec<String> {
                let mut out = Vec::new();
                while out.len() < n {
                    let name = format!("{w} {}", nouns[rng.gen_range(0..nouns.len())]);
                    if used.insert(name.clone()) {
                        out.push(name);
                    }
                }
                out
            };
            let p = draw(n_placed);
            let t = draw(n_table);
            placed.push(p);
            table.push(t);
        }
        let names = if rng.gen_bool(0.5) {
            let mut names: Vec<&str> = GENERIC_RECEPTACLES.to_vec();
            names.shuffle(rng);
            names[..k].iter().map(|s| s.to_string()).collect()
        } else {
            let word = CONTAINER_WORDS[rng.gen_range(0..CONTAINER_WORDS.len())];
            words[..k].iter().map(|w| format!("{w} {word}")).collect()
        };
        assemble(rng, names, placed, table)
    }

    fn distracting(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let (scene, answers) = self.category(rng)?;
        let words = Self::modifiers(rng);
        let words = &words[..rng.gen_range(2..=3)];
        let mut rename = |n: &String| format!("{} {n}", words[rng.gen_range(0..words.len())]);
        let receptacles: Vec<Receptacle> = scene
            .receptacles()
            .iter()
            .map(|r| Receptacle {
                name: r.name.clone(),
                objects: r.objects.iter().map(&mut rename).collect(),
            })
            .collect();
        let table = scene.table().iter().map(&mut rename).collect();
        Some((NamedScene::new(receptacles, table).ok()?, answers))
    }

    fn benchmark(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let i = rng.gen_range(0..self.benchmark.len().max(1));
        let (scene, goals) = self.benchmark.get(i)?;
        let mut names: Vec<&str> = GENERIC_RECEPTACLES.to_vec();
        names.shuffle(rng);
        let receptacles = scene
            .receptacles()
            .iter()
            .zip(names)
            .map(|(r, n)| Receptacle {
                name: n.to_string(),
                objects: r.objects.clone(),
            })
            .collect();
        let scene = NamedScene::new(receptacles, scene.table().to_vec()).ok()?;
        let answers = goals.iter().map(|&c| vec![c]).collect();
        Some((scene, answers))
    }

    fn housekeep(&self, rng: &mut ChaCha8Rng) -> Option<(NamedScene, Vec<Vec<usize>>)> {
        let hk = &self.housekeep;
        let mut objects: Vec<&(String, Vec<usize>)> = hk.accepted.iter().collect();
        objects.shuffle(rng);
        let n = rng.gen_range(4..=objects.len().min(9));
        let objects = &objects[..n];
        let mut places: Vec<usize> = (0..hk.places.len()).collect();
        places.shuffle(rng);
        let mut chosen: Vec<usize> = places[..rng.gen_range(8..=24).min(places.len())].to_vec();
        for (_, ok) in objects {
            if !ok.iter().any(|p| chosen.contains(p)) {
                chosen.push(ok[rng.gen_range(0..ok.len())]);
            }
        }
        chosen.shuffle(rng);
        let n_placed = n / 2;
        let mut receptacles: Vec<Receptacle> = chosen
            .iter()
            .map(|&p| Receptacle {
                name: hk.places[p].replacen('|', " 0 ", 1),
                objects: Vec::new(),
            })
            .collect();
        let mut table = Vec::new();
        let mut answers = Vec::new();
        for (i, (name, ok)) in objects.iter().enumerate() {
            let right: Vec<usize> = chosen
                .iter()
                .enumerate()
                .filter(|(_, p)| ok.contains(p))
                .map(|(r, _)| r)
                .collect();
            if i < n_placed {
                receptacles[right[rng.gen_range(0..right.len())]]
                    .objects
                    .push(name.clone());
            } else {
                table.push(name.clone());
                answers.push(right);
            }
        }
        Some((NamedScene::new(receptacles, table).ok()?, answers))
    }
}

/// Generates `config.scenes` scenes, the rules mixed in fixed shares.
pub fn generate_open(
    knowledge: &Knowledge,
    lexicon: &Lexicon,
    config: &OpenConfig,
) -> Result<Vec<OpenScene>, DatasetError> {
    let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(config.seed);
    let pools = Pools::new(lexicon);
    if pools.roots.is_empty() {
        return Err(DatasetError::Config(
            "no household root synset is in the lexicon".into(),
        ));
    }
    let benchmark_config = DatasetConfig {
        seed: config.seed ^ 0xC0_5E,
        goal_scenes_per_schema: 200,
        unseen_goal_scenes_per_schema: 10,
        ..DatasetConfig::default()
    };
    let dataset = generate(knowledge, &benchmark_config, &mut |_| {})?;
    let train = dataset
        .splits
        .get(&SplitName::Train)
        .map(Vec::as_slice)
        .unwrap_or_default();
    let generator = Generator {
        pools,
        benchmark: train
            .iter()
            .filter_map(|e| {
                let answers: Vec<usize> =
                    consor_scene::schema::table_targets(&e.initial, e.goal.containers())
                        .into_iter()
                        .map(|c| c - 1)
                        .collect();
                // People's names (`soap dispenser`), not the AI2-THOR type names.
                let named = NamedScene::from_known(&e.initial, knowledge);
                let lower = |names: &[String]| -> Vec<String> {
                    names
                        .iter()
                        .map(|n| {
                            knowledge.lookup(n).map_or_else(
                                |_| n.clone(),
                                |id| knowledge.object(id).display_name.to_lowercase(),
                            )
                        })
                        .collect()
                };
                let receptacles = named
                    .receptacles()
                    .iter()
                    .map(|r| Receptacle {
                        name: r.name.clone(),
                        objects: lower(&r.objects),
                    })
                    .collect();
                Some((
                    NamedScene::new(receptacles, lower(named.table())).ok()?,
                    answers,
                ))
            })
            .collect(),
        housekeep: HousekeepPlaces::builtin()?,
    };
    let mut out = Vec::with_capacity(config.scenes);
    let mut tries = 0usize;
    while out.len() < config.scenes {
        tries += 1;
        if tries > config.scenes * 20 + 1000 {
            return Err(DatasetError::Config(
                "the broad-vocabulary generator keeps failing to draw scenes".into(),
            ));
        }
        let roll: f64 = rng.gen();
        let mut acc = 0.0;
        let rule = OpenRule::ALL
            .into_iter()
            .find(|r| {
                acc += r.share();
                roll < acc
            })
            .unwrap_or(OpenRule::Category);
        let made = match rule {
            OpenRule::Category => generator.category(&mut rng),
            OpenRule::BroadCategory => generator.broad(&mut rng),
            OpenRule::Attribute => generator.attribute(&mut rng),
            OpenRule::DistractingModifiers => generator.distracting(&mut rng),
            OpenRule::Benchmark => generator.benchmark(&mut rng),
            OpenRule::Housekeep => generator.housekeep(&mut rng),
        };
        if let Some((scene, answers)) = made {
            if scene.table().is_empty() {
                continue;
            }
            out.push(OpenScene {
                id: format!("{}-{}", rule.name(), out.len()),
                rule,
                scene,
                answers,
            });
        }
    }
    Ok(out)
}
