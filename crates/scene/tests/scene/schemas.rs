//! The four schemas on hand-checked object sets (docs/spec.md §3).

use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::schema::{
    dataset_goals, is_aliased, is_pure_class, uniform, Partition, SchemaGoals,
};
use consor_scene::Schema;

fn ids(names: &[&str]) -> Vec<ObjectId> {
    names
        .iter()
        .map(|n| Knowledge::builtin().lookup(n).unwrap())
        .collect()
}

fn goal(schema: Schema, names: &[&str]) -> Option<Vec<Vec<String>>> {
    let k = Knowledge::builtin();
    schema.goal(k, &ids(names)).unwrap().map(|p| p.names(k))
}

fn groups(gs: &[&[&str]]) -> Option<Vec<Vec<String>>> {
    Some(
        gs.iter()
            .map(|g| g.iter().map(|s| s.to_string()).collect())
            .collect(),
    )
}

#[test]
fn class_links_pairs_below_the_threshold() {
    // 1 − WuP: Apple–Potato 0.294, Cup–Bowl 0.176 (< 0.3); across the pairs ≥ 0.3.
    assert_eq!(
        goal(Schema::Class, &["Apple", "Cup", "Potato", "Bowl"]),
        groups(&[&["Apple", "Potato"], &["Bowl", "Cup"]])
    );
    // Cloth–Towel 0.143 together; Book–Newspaper 0.5 apart.
    assert_eq!(
        goal(Schema::Class, &["Towel", "Book", "Cloth", "Newspaper"]),
        groups(&[&["Book"], &["Cloth", "Towel"], &["Newspaper"]])
    );
}

#[test]
fn threshold_is_strict_and_computed_in_f64() {
    // NLTK's WuP(Pen, Pot) is exactly 0.7; 1 − 0.7 = 0.30000000000000004 is not < 0.3.
    let k = Knowledge::builtin();
    let (pen, pot) = (ids(&["Pen"])[0], ids(&["Pot"])[0]);
    assert_eq!(k.wup_similarity(pen, pot), Some(0.7));
    assert_eq!(
        Schema::Class.distance(k, pen, pot).unwrap(),
        0.30000000000000004
    );
    assert_eq!(
        goal(Schema::Class, &["Pen", "Pot"]),
        groups(&[&["Pen"], &["Pot"]])
    );
}

#[test]
fn utility_uses_the_retail_tree() {
    // sim: Book–Newspaper 1 (same leaf), WineBottle–Bottle 0.615, Bottle–Cloth 0.429
    // (distance 0.571 < 0.59); Towel is at most 0.364 from the others.
    assert_eq!(
        goal(
            Schema::Utility,
            &[
                "Book",
                "Newspaper",
                "WineBottle",
                "Bottle",
                "Cloth",
                "Towel"
            ]
        ),
        groups(&[
            &["Book", "Newspaper"],
            &["Bottle", "Cloth", "WineBottle"],
            &["Towel"]
        ])
    );
}

#[test]
fn affordance_uses_jaccard_distance() {
    // Cup = Bowl (distance 0), SoapBottle–Cup 1/3 (< 0.4), Book–Newspaper 0.5,
    // DishSponge ≥ 0.667 from all of them.
    assert_eq!(
        goal(
            Schema::Affordance,
            &[
                "Cup",
                "Bowl",
                "SoapBottle",
                "DishSponge",
                "Book",
                "Newspaper"
            ]
        ),
        groups(&[
            &["Book"],
            &["Bowl", "Cup", "SoapBottle"],
            &["DishSponge"],
            &["Newspaper"]
        ])
    );
}

#[test]
fn single_linkage_chains_through_intermediates() {
    // WineBottle–Bottle 0.053 and Bottle–Cup are linked under class through chains even
    // when the ends are far apart: every member must be reachable by links < 0.3.
    let k = Knowledge::builtin();
    let names = ["WineBottle", "Bottle", "Cup", "Bowl", "Tomato", "Potato"];
    let objects = ids(&names);
    let p = Schema::Class.goal(k, &objects).unwrap().unwrap();
    for g in p.groups() {
        for &a in g {
            // a is linked (< 0.3) to some other member, unless it is alone.
            let linked = g
                .iter()
                .any(|&b| b != a && Schema::Class.distance(k, a, b).unwrap() < 0.3);
            let alone = g.iter().all(|&b| b == a);
            assert!(linked || alone, "{} not linked in its group", k.name(a));
        }
    }
    // No link crosses two groups.
    for (i, g) in p.groups().iter().enumerate() {
        for h in &p.groups()[i + 1..] {
            for &a in g {
                for &b in h {
                    assert!(Schema::Class.distance(k, a, b).unwrap() >= 0.3);
                }
            }
        }
    }
}

#[test]
fn a_single_cluster_is_rejected() {
    // Cup and Bowl: linked under class (0.176) and affordance (equal labels).
    let k = Knowledge::builtin();
    let objects = ids(&["Cup", "Bowl", "Cup"]);
    assert_eq!(Schema::Class.goal(k, &objects).unwrap(), None);
    assert_eq!(Schema::Affordance.goal(k, &objects).unwrap(), None);
    let goals = SchemaGoals::compute(k, &objects).unwrap();
    assert_eq!(goals.aliased, None);
    assert_eq!(dataset_goals(k, &objects).unwrap(), None);
}

#[test]
fn one_of_everything_splits_instances() {
    assert_eq!(
        goal(Schema::Ooe, &["Bowl", "Cup", "Bowl", "Apple", "Bowl"]),
        groups(&[&["Apple", "Bowl", "Cup"], &["Bowl"], &["Bowl"]])
    );
    // On the uniform list every container holds one of every category.
    let list = uniform(&ids(&["Bowl", "Cup", "Bowl"]));
    let k = Knowledge::builtin();
    let names: Vec<&str> = list.iter().map(|&o| k.name(o)).collect();
    assert_eq!(names, ["Bowl", "Bowl", "Cup", "Cup"]);
    assert_eq!(
        Schema::Ooe.goal(k, &list).unwrap().unwrap().names(k),
        groups(&[&["Bowl", "Cup"], &["Bowl", "Cup"]]).unwrap()
    );
}

#[test]
fn instances_of_a_category_share_a_container() {
    let k = Knowledge::builtin();
    let objects = ids(&["Bowl", "Apple", "Bowl", "Potato", "Bowl", "Cup"]);
    for s in [Schema::Class, Schema::Utility, Schema::Affordance] {
        if let Some(p) = s.goal(k, &objects).unwrap() {
            let holding: Vec<usize> = (0..p.len())
                .filter(|&i| p.groups()[i].contains(&ids(&["Bowl"])[0]))
                .collect();
            assert_eq!(holding.len(), 1, "{s}");
            assert_eq!(p.num_objects(), 6);
        }
    }
}

#[test]
fn aliasing_and_pure_class() {
    let k = Knowledge::builtin();
    // The verdict against its definition, computed here from the partitions.
    for names in [
        &["Apple", "Potato", "Cup", "Bowl"][..],
        &["Book", "Newspaper", "Cloth", "Towel", "Pen"][..],
        &["Bowl", "Bowl", "Cup", "Spoon", "Plate"][..],
    ] {
        let objects = ids(names);
        let Some(goals) = dataset_goals(k, &objects).unwrap() else {
            assert_eq!(is_aliased(k, &objects).unwrap(), None, "{names:?}");
            continue;
        };
        let u = uniform(&objects);
        let on_uniform: Vec<_> = Schema::ALL
            .iter()
            .map(|s| s.goal(k, &u).unwrap().unwrap())
            .collect();
        let differ = |gs: &[consor_scene::Partition]| {
            (0..4).any(|i| (i + 1..4).any(|j| matches!(gs[i].distance(&gs[j]), Some(d) if d > 0)))
        };
        assert_eq!(
            is_aliased(k, &objects).unwrap(),
            Some(differ(&goals) || differ(&on_uniform)),
            "{names:?}"
        );
    }
    // The same three, by hand: all schemas agree / class and affordance both give 3
    // groups that differ / class rejects (everything is tableware).
    let verdicts: Vec<Option<bool>> = [
        &["Apple", "Potato", "Cup", "Bowl"][..],
        &["Book", "Newspaper", "Cloth", "Towel", "Pen"][..],
        &["Bowl", "Bowl", "Cup", "Spoon", "Plate"][..],
    ]
    .iter()
    .map(|n| is_aliased(k, &ids(n)).unwrap())
    .collect();
    assert_eq!(verdicts, [Some(false), Some(true), None]);
}

#[test]
fn pure_class_means_some_goal_has_one_container_per_category() {
    // Hand-made partitions of Apple ×2, Book, Pen (three categories).
    let objects = ids(&["Apple", "Apple", "Book", "Pen"]);
    let (apple, book, pen) = (objects[0], objects[2], objects[3]);
    let per_category = Partition::new(vec![vec![apple, apple], vec![book], vec![pen]]);
    let food_and_rest = Partition::new(vec![vec![apple, apple], vec![book, pen]]);
    let one_of_each = Partition::new(vec![vec![apple, book, pen], vec![apple]]);
    assert!(is_pure_class(
        &[food_and_rest.clone(), per_category],
        &objects
    ));
    assert!(!is_pure_class(
        &[food_and_rest, one_of_each.clone()],
        &objects
    ));
    assert!(!is_pure_class(&[], &objects));
}

#[test]
fn schema_names_round_trip() {
    for s in Schema::ALL {
        assert_eq!(s.name().parse::<Schema>().unwrap(), s);
    }
    assert!("colour".parse::<Schema>().is_err());
}
