//! The stepping order of a system's instances: Gauss-Seidel steps them in a topological order
//! of the connection graph (an instance after the ones feeding it), found here.

/// Kahn's algorithm over instance indices, ties broken by declaration order, for the edges
/// (from, to) of `n` instances (a connection's source and destination instance); on a cycle,
/// returns it as a closed path `[a, b, ..., a]`.
pub fn topological_order(
    n: usize,
    edges: impl IntoIterator<Item = (usize, usize)>,
) -> std::result::Result<Vec<usize>, Vec<usize>> {
    let mut succ = vec![Vec::new(); n];
    let mut indeg = vec![0usize; n];
    for (from, to) in edges {
        if from != to && !succ[from].contains(&to) {
            succ[from].push(to);
            indeg[to] += 1;
        }
    }
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let Some(next) = (0..n).find(|&i| !done[i] && indeg[i] == 0) else {
            // Every node left has a predecessor left: walking backwards must repeat a node.
            let start = (0..n).find(|&i| !done[i]).unwrap_or(0);
            let mut path = vec![start];
            let mut cur = start;
            while let Some(p) = (0..n).find(|&p| !done[p] && p != cur && succ[p].contains(&cur)) {
                if let Some(pos) = path.iter().position(|&q| q == p) {
                    let mut cycle: Vec<usize> = path[pos..].iter().rev().copied().collect();
                    // Start at the first declared instance, for a stable message.
                    let m = (0..cycle.len()).min_by_key(|&i| cycle[i]).unwrap_or(0);
                    cycle.rotate_left(m);
                    cycle.push(cycle[0]);
                    return Err(cycle);
                }
                path.push(p);
                cur = p;
            }
            return Err(path);
        };
        done[next] = true;
        order.push(next);
        for &s in &succ[next] {
            indeg[s] -= 1;
        }
    }
    Ok(order)
}
