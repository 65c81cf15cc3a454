//! What a partition can give a task, as `sinfo` reports it (CPUs, memory and generic resources of each
//! node, the time limit), and the check of a task's [`Resources`] against it: Slurm accepts a task that
//! asks for more CPUs than any node has and leaves it pending for ever, so such a request is refused here,
//! before anything is submitted, with what the partition has.

use super::{Resources, TimeLimit};

/// One node of a partition.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub name: String,
    pub cpus: usize,
    pub memory_megabytes: u64,
    /// Generic resources: name, type (where the node names one), count.
    pub gres: Vec<(String, Option<String>, u64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Partition {
    pub name: String,
    /// The partition a job lands in when it names none.
    pub default: bool,
    pub time_limit: TimeLimit,
    pub nodes: Vec<Node>,
}

/// The `sinfo` format [`parse`] reads: one line per node and partition.
pub const SINFO_FORMAT: &str = "%P|%N|%c|%m|%G|%l";

/// The generic resources of `sinfo`'s `%G`: `(null)`, `gpu:1`, `gpu:a100:4(S:0-1),mps:200`.
fn parse_gres(text: &str) -> Vec<(String, Option<String>, u64)> {
    // the socket bindings in parentheses may hold commas
    let mut plain = String::new();
    let mut depth = 0;
    for c in text.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ if depth == 0 => plain.push(c),
            _ => {}
        }
    }
    plain
        .split(',')
        .filter_map(|g| {
            let p: Vec<&str> = g.trim().split(':').collect();
            match p[..] {
                [name] if !name.is_empty() => Some((name.to_string(), None, 1)),
                [name, n] => n.parse().ok().map(|n| (name.to_string(), None, n)),
                [name, kind, n, ..] => n.parse().ok().map(|n| (name.to_string(), Some(kind.to_string()), n)),
                _ => None,
            }
        })
        .collect()
}

/// The partitions in the output of `sinfo -h -N -o SINFO_FORMAT`; lines that do not parse are left out.
pub fn parse(sinfo: &str) -> Vec<Partition> {
    let mut partitions: Vec<Partition> = Vec::new();
    for line in sinfo.lines() {
        let f: Vec<&str> = line.trim().split('|').collect();
        let [name, node, cpus, memory, gres, limit] = f[..] else { continue };
        let leading = |s: &str| s.chars().take_while(char::is_ascii_digit).collect::<String>();
        let (Ok(cpus), Ok(memory_megabytes)) = (leading(cpus).parse(), leading(memory).parse()) else { continue };
        let default = name.ends_with('*');
        let name = name.trim_end_matches('*').to_string();
        let time_limit = limit.parse().unwrap_or(TimeLimit::Unlimited);
        let node = Node { name: node.to_string(), cpus, memory_megabytes, gres: parse_gres(gres) };
        match partitions.iter_mut().find(|p| p.name == name) {
            Some(p) => p.nodes.push(node),
            None => partitions.push(Partition { name, default, time_limit, nodes: vec![node] }),
        }
    }
    partitions
}

/// The partitions of the cluster this machine submits to; `None` where `sinfo` is missing or cannot
/// reach a controller (the script is then written unchecked).
pub fn query() -> Option<Vec<Partition>> {
    let out = std::process::Command::new("sinfo").args(["-h", "-N", "-o", SINFO_FORMAT]).output().ok()?;
    let partitions = parse(&String::from_utf8_lossy(&out.stdout));
    (out.status.success() && !partitions.is_empty()).then_some(partitions)
}

impl Node {
    fn gres_count(&self, name: &str, kind: Option<&str>) -> u64 {
        self.gres.iter().filter(|(n, k, _)| n == name && kind.is_none_or(|kind| k.as_deref() == Some(kind))).map(|g| g.2).sum()
    }
}

/// The partition the task lands in (the one it names, or the default), and that some node of it can give
/// everything the task asks for; else why not, with what the partition has and the flag to change.
pub fn check<'a>(partitions: &'a [Partition], r: &Resources) -> Result<&'a Partition, String> {
    let names = || partitions.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ");
    let p = match &r.partition {
        Some(name) => partitions
            .iter()
            .find(|p| &p.name == name)
            .ok_or_else(|| format!("--partition {name}: no such partition on this cluster (sinfo lists {})", names()))?,
        None => partitions
            .iter()
            .find(|p| p.default)
            .ok_or_else(|| format!("this cluster has no default partition: name one with --partition ({})", names()))?,
    };
    if r.time > p.time_limit {
        return Err(format!(
            "--time {}: partition {} allows at most {}; ask for --time {} or less",
            r.time, p.name, p.time_limit, p.time_limit
        ));
    }
    let most = |f: &dyn Fn(&Node) -> u64| p.nodes.iter().map(f).max().unwrap_or(0);
    let cpus = most(&|n| n.cpus as u64);
    if r.cpus_per_task as u64 > cpus {
        return Err(format!(
            "--cpus-per-task {}: the nodes of partition {} have at most {cpus} CPUs, and Slurm would leave the tasks pending \
             for ever; ask for --cpus-per-task {cpus} or fewer",
            r.cpus_per_task, p.name
        ));
    }
    if let Some(mem) = r.mem {
        let memory = most(&|n| n.memory_megabytes);
        if mem.megabytes > memory {
            return Err(format!(
                "--mem {mem}: the nodes of partition {} have at most {memory} MB; ask for --mem {memory}M or less",
                p.name
            ));
        }
    }
    if let Some(g) = &r.gres {
        let have = most(&|n| n.gres_count(&g.name, g.kind.as_deref()));
        if g.count > have {
            let what = if have == 0 { "none".to_string() } else { format!("at most {have}") };
            return Err(format!("--gres {g}: the nodes of partition {} have {what} of it (sinfo: {})", p.name, gres_summary(p)));
        }
    }
    let fits = |n: &Node| {
        n.cpus >= r.cpus_per_task
            && r.mem.is_none_or(|m| n.memory_megabytes >= m.megabytes)
            && r.gres.as_ref().is_none_or(|g| n.gres_count(&g.name, g.kind.as_deref()) >= g.count)
    };
    if !p.nodes.iter().any(fits) {
        return Err(format!(
            "no node of partition {} has {} CPUs{}{} at once: ask for less",
            p.name,
            r.cpus_per_task,
            r.mem.map(|m| format!(", {m} of memory")).unwrap_or_default(),
            r.gres.as_ref().map(|g| format!(", {g}")).unwrap_or_default()
        ));
    }
    Ok(p)
}

/// The generic resources of a partition's nodes, for messages.
fn gres_summary(p: &Partition) -> String {
    let mut all: Vec<String> = p
        .nodes
        .iter()
        .flat_map(|n| {
            n.gres.iter().map(|(name, kind, count)| format!("{name}:{}{count}", kind.as_ref().map(|k| format!("{k}:")).unwrap_or_default()))
        })
        .collect();
    all.sort();
    all.dedup();
    if all.is_empty() {
        "none".into()
    } else {
        all.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two partitions: `cpu` (default, two nodes of 2 and 32 CPUs, one day) and `gpu` (two A100s, no limit).
    const SINFO: &str = "cpu*|n1|2|4000|(null)|1-00:00:00\n\
                         cpu*|n2|32|128000+|(null)|1-00:00:00\n\
                         gpu|g1|16|64000|gpu:a100:2(S:0,1),mps:100|infinite\n";

    fn asks(f: impl FnOnce(&mut Resources)) -> Result<String, String> {
        let mut r = Resources { time: "2:00:00".parse().unwrap(), ..Default::default() };
        f(&mut r);
        check(&parse(SINFO), &r).map(|p| p.name.clone())
    }

    #[test]
    fn sinfo_lines_become_partitions_with_their_nodes() {
        let p = parse(SINFO);
        assert_eq!(p.len(), 2);
        assert!(p[0].default && !p[1].default);
        assert_eq!(p[0].time_limit, TimeLimit::Minutes(1440));
        assert_eq!(p[1].time_limit, TimeLimit::Unlimited);
        assert_eq!(p[0].nodes.iter().map(|n| (n.cpus, n.memory_megabytes)).collect::<Vec<_>>(), [(2, 4000), (32, 128000)]);
        assert_eq!(p[1].nodes[0].gres, [("gpu".into(), Some("a100".into()), 2), ("mps".into(), None, 100)]);
        assert!(parse("garbage\n\n").is_empty());
    }

    #[test]
    fn what_some_node_can_give_is_accepted_in_the_partition_asked_for() {
        assert_eq!(asks(|_| {}).unwrap(), "cpu", "the default partition");
        assert_eq!(asks(|r| r.cpus_per_task = 32).unwrap(), "cpu");
        let gpu = |r: &mut Resources| {
            r.partition = Some("gpu".into());
            r.gres = Some("gpu:2".parse().unwrap());
            r.time = TimeLimit::Unlimited;
        };
        assert_eq!(asks(gpu).unwrap(), "gpu");
        assert_eq!(
            asks(|r| {
                gpu(r);
                r.gres = Some("gpu:a100:1".parse().unwrap())
            })
            .unwrap(),
            "gpu"
        );
    }

    #[test]
    fn what_no_node_can_give_is_refused_with_what_there_is_and_the_flag() {
        let e = asks(|r| r.cpus_per_task = 33).unwrap_err();
        assert!(e.contains("--cpus-per-task 33") && e.contains("at most 32 CPUs") && e.contains("pending"), "{e}");
        let e = asks(|r| r.partition = Some("bigmem".into())).unwrap_err();
        assert!(e.contains("no such partition") && e.contains("cpu, gpu"), "{e}");
        let e = asks(|r| r.time = "2-0".parse().unwrap()).unwrap_err();
        assert!(e.contains("at most 1-00:00:00"), "{e}");
        assert!(asks(|r| r.time = TimeLimit::Unlimited).unwrap_err().contains("--time UNLIMITED"));
        let e = asks(|r| r.mem = Some("200G".parse().unwrap())).unwrap_err();
        assert!(e.contains("at most 128000 MB"), "{e}");
        let e = asks(|r| r.gres = Some("gpu:1".parse().unwrap())).unwrap_err();
        assert!(e.contains("have none of it"), "{e}");
        let e = asks(|r| {
            r.partition = Some("gpu".into());
            r.time = TimeLimit::Unlimited;
            r.gres = Some("gpu:v100:1".parse().unwrap())
        })
        .unwrap_err();
        assert!(e.contains("gpu:a100:2"), "says what the nodes have: {e}");
        // each alone fits a node, not both on one
        let e = asks(|r| {
            r.cpus_per_task = 32;
            r.mem = Some("4000".parse().unwrap());
            r.partition = Some("cpu".into())
        });
        assert!(e.is_ok(), "n2 has 32 CPUs and 128 GB: {e:?}");
        let two_kinds = parse("p*|a|32|1000|(null)|infinite\np*|b|2|64000|(null)|infinite\n");
        let both = check(&two_kinds, &Resources { cpus_per_task: 32, mem: Some("64000".parse().unwrap()), ..Default::default() });
        assert!(both.unwrap_err().contains("at once"));
    }
}
