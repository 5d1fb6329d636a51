"""Straight-line C++ for the LU factorization of a cell model's implicit
block and the solves with it, one loop over the cells.

The semi-implicit scheme solves with W = I - gamma dt J~ on the block twice
per step.  Planned at run time (TimeIntegrator), each elimination operation
is one pass over the batch, with three loads and a store per cell and
operation; written out here for the block's pattern, every cell keeps its
block in registers (or the first-level cache) through the whole
factorization.  The pivot order is the greedy minimum-fill order, as in
TimeIntegrator::elimination_order: symmetric, so the diagonal stays the
pivot and no pivoting is needed (W of the models' exchange systems is
diagonally dominant).
"""


def elimination_order(nz, m):
    """Greedy minimum fill on the m x m pattern nz (row-major booleans, the
    diagonal set): the next pivot creates the fewest new entries, then
    needs the fewest operations, then has the lowest index."""
    nz = list(nz)
    done = [False] * m
    order = []
    for _ in range(m):
        best = None
        for k in range(m):
            if done[k]:
                continue
            rows = [i for i in range(m) if not done[i] and i != k and nz[i * m + k]]
            cols = [j for j in range(m) if not done[j] and j != k and nz[k * m + j]]
            fill = sum(1 for i in rows for j in cols if not nz[i * m + j])
            key = (fill, len(rows) * (len(cols) + 1))
            if best is None or key < best[0]:
                best = (key, k)
        p = best[1]
        done[p] = True
        order.append(p)
        for i in range(m):
            if not done[i] and nz[i * m + p]:
                for j in range(m):
                    if not done[j] and nz[p * m + j]:
                        nz[i * m + j] = True
    return order


def block_elimination(name, states, pattern):
    """C++ of `factorize_<name>` and `solve_<name>` for the block of the
    model's states `states` (their indices) with the kernel's `pattern`.

    factorize(n, ld, gamma_dt, W): W holds the kernel's entries of J~ where
    the pattern is set; afterwards the factors of W = I - gamma_dt J~
    (unit lower factor below, upper above the diagonal, the reciprocals of
    the pivots on it) at every entry that the factorization fills.
    solve(n, ld, W, v): solves W x = v for the block's rows of the state
    arrays v, in place."""
    m = len(states)
    nz = [bool(pattern[e]) or e // m == e % m for e in range(m * m)]
    order = elimination_order(nz, m)
    filled = list(nz)
    ops = []  # ("div", i, p) or ("sub", i, j, p): w_ij -= w_ip w_pj
    for k, p in enumerate(order):
        rest = order[k + 1:]
        for i in rest:
            if not filled[i * m + p]:
                continue
            ops.append(("div", i, p))
            for j in rest:
                if filled[p * m + j]:
                    filled[i * m + j] = True
                    ops.append(("sub", i, j, p))

    def w(i, j):
        return f"w{i * m + j}"

    f = [f"void factorize_{name}(const std::size_t n_cells, const std::size_t ld, "
         "const double *MYOCEM_RESTRICT gamma_dt, double *MYOCEM_RESTRICT W)",
         "{", "#pragma omp simd", "  for (std::size_t c = 0; c < n_cells; ++c)", "  {",
         "    const double g = gamma_dt[c];"]
    for e in range(m * m):
        i, j = divmod(e, m)
        if pattern[e]:
            f.append(f"    double {w(i, j)} = {'1.0 ' if i == j else ''}- g * W[{e} * ld + c];")
        elif i == j:
            f.append(f"    double {w(i, j)} = 1.0;")
        elif filled[e]:
            f.append(f"    double {w(i, j)} = 0.0;")
    reciprocal = set()
    for op in ops:
        if op[0] == "div":
            _, i, p = op
            if p not in reciprocal:
                f.append(f"    {w(p, p)} = 1.0 / {w(p, p)};")
                reciprocal.add(p)
            f.append(f"    {w(i, p)} *= {w(p, p)};")
        else:
            _, i, j, p = op
            f.append(f"    {w(i, j)} -= {w(i, p)} * {w(p, j)};")
    for p in range(m):
        if p not in reciprocal:
            f.append(f"    {w(p, p)} = 1.0 / {w(p, p)};")
    for e in range(m * m):
        if filled[e]:
            f.append(f"    W[{e} * ld + c] = {w(*divmod(e, m))};")
    f += ["  }", "}"]

    s = [f"void solve_{name}(const std::size_t n_cells, const std::size_t ld, "
         "const double *MYOCEM_RESTRICT W, double *MYOCEM_RESTRICT v)",
         "{", "#pragma omp simd", "  for (std::size_t c = 0; c < n_cells; ++c)", "  {"]
    for i in range(m):
        s.append(f"    double x{i} = v[{states[i]} * ld + c];")
    position = {p: k for k, p in enumerate(order)}
    for i in order:  # forward, unit lower factor
        for j in order[:position[i]]:
            if filled[i * m + j]:
                s.append(f"    x{i} -= W[{i * m + j} * ld + c] * x{j};")
    for i in reversed(order):  # backward, upper factor
        for j in order[position[i] + 1:]:
            if filled[i * m + j]:
                s.append(f"    x{i} -= W[{i * m + j} * ld + c] * x{j};")
        s.append(f"    x{i} *= W[{i * m + i} * ld + c];")
    for i in range(m):
        s.append(f"    v[{states[i]} * ld + c] = x{i};")
    s += ["  }", "}"]
    return "\n".join(f) + "\n\n" + "\n".join(s) + "\n", sum(1 for op in ops)
