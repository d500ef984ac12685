#pragma once
// Best-first search over a 3-D grid of cells with 26 neighbours: the one A* loop behind the
// 3+3 planner's searches (joints 1-3 for the wrist box, joints 1-3 with the wrist fixed, the
// wrist joints' own route). The caller says what a cell costs to settle and to reach; the
// loop, the open list's order and the tie-breaking are shared, so every search breaks ties
// the same way.

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <queue>
#include <vector>

namespace handey {

/// A cell of the grid by its three indices.
struct GridCell {
  std::array<int, 3> i{0, 0, 0};
};

/// A cell packed into one key (21 bits per index).
inline std::uint64_t gridKey(const GridCell& c) {
  return static_cast<std::uint64_t>(c.i[0]) | static_cast<std::uint64_t>(c.i[1]) << 21 |
         static_cast<std::uint64_t>(c.i[2]) << 42;
}
inline GridCell gridCell(std::uint64_t key) {
  constexpr std::uint64_t mask = (1ull << 21) - 1;
  return {{static_cast<int>(key & mask), static_cast<int>(key >> 21 & mask),
           static_cast<int>(key >> 42 & mask)}};
}

/// The parent of a search's first cells.
constexpr std::uint64_t kNoGridParent = ~0ull;

/// The 26 neighbour offsets; direction 25 - d is the opposite of d.
struct GridDirection {
  int dx, dy, dz;
};
constexpr std::array<GridDirection, 26> kGridDirections = [] {
  std::array<GridDirection, 26> out{};
  int n = 0;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx != 0 || dy != 0 || dz != 0) out[n++] = {dx, dy, dz};
      }
    }
  }
  return out;
}();
constexpr int oppositeGridDirection(int d) { return 25 - d; }

inline GridCell gridNeighbour(const GridCell& c, int d) {
  const GridDirection& o = kGridDirections[static_cast<size_t>(d)];
  return {{c.i[0] + o.dx, c.i[1] + o.dy, c.i[2] + o.dz}};
}
inline bool insideGrid(const GridCell& c, const std::array<int, 3>& size) {
  return c.i[0] >= 0 && c.i[1] >= 0 && c.i[2] >= 0 && c.i[0] < size[0] && c.i[1] < size[1] &&
         c.i[2] < size[2];
}

/// What a search knows of a cell: its state (checked once, kept across searches on the same
/// table) and the current search's cost, parent and whether it is settled.
struct GridNode {
  std::uint64_t key = 0;
  std::uint64_t parent = 0;
  double g = std::numeric_limits<double>::infinity();
  std::int8_t state = 0;  ///< 0 unknown, 1 free, 2 colliding (for the model of its table)
  std::int8_t flood = 0;  ///< which free-point flood (1 start, 2 goal) has queued it
  bool closed = false;
  /// Edges to the 26 neighbours (bit d: direction d of kGridDirections) found free / blocked;
  /// the search never steps along a blocked one.
  std::uint32_t edge_free = 0, edge_blocked = 0;
  bool used = false;
};

/// A flat hash map of grid cells (open addressing; the searches touch many cells).
class GridCellTable {
 public:
  GridCellTable() { slots_.resize(1 << 12); }
  /// The cell's node, inserted when new. Inserting may move every node: references taken
  /// before an insertion are not valid after it.
  GridNode& at(std::uint64_t key);
  size_t size() const { return count_; }
  /// Forgets the search state, keeps what is known of the cells.
  void resetSearch();

 private:
  std::vector<GridNode> slots_;
  size_t count_ = 0;
  GridNode& probe(std::uint64_t key);
  void grow();
};

/// An entry of the open list: a way to reach `key` from `parent` at cost g, priority f.
struct GridEntry {
  double f, g;
  std::uint64_t key, parent;
  bool operator<(const GridEntry& o) const {
    // std::priority_queue is a max-heap: the smallest f on top; ties by key, deterministic.
    if (f != o.f) return f > o.f;
    return key > o.key;
  }
};
using GridOpenList = std::priority_queue<GridEntry>;

/// The cost and priority of a queued way to a cell.
struct GridStep {
  double g, f;
};

enum class GridSearchEnd {
  Goal,       ///< a settled cell passed the goal test
  Exhausted,  ///< the open list ran empty
  Stopped,    ///< the caller's stop test said so (its reason is the caller's to keep)
};

struct GridSearchResult {
  GridSearchEnd end = GridSearchEnd::Exhausted;
  std::uint64_t goal = kNoGridParent;  ///< the cell that passed the goal test
};

/// The search: pops the best entry of `open` (seeded by the caller) until the goal test
/// passes, the list runs empty or `stop` says so. Per popped entry, skipped when its cell is
/// closed or `settle(entry, node)` refuses it (the cell's own check and that of the edge
/// from its parent, made only when the search needs them); otherwise the cell is closed with
/// the entry's parent, and `is_goal(entry)` tested. Then every neighbour inside `size`, not
/// along a blocked edge, not closed and not known colliding, is offered to
/// `step(cell, direction, neighbour, g, best_g)`, which returns its cost and priority or
/// nothing when that way is not worth queueing; the neighbour's best g becomes the least
/// queued.
///  stop: () -> bool, checked before each pop.
///  settle: (const GridEntry&, GridNode&) -> bool; must not insert into `table`.
///  is_goal: (const GridEntry&) -> bool.
///  step: (const GridCell&, int, const GridCell&, double, double) -> std::optional<GridStep>.
template <class Stop, class Settle, class IsGoal, class Step>
GridSearchResult gridSearch(GridCellTable& table, GridOpenList& open,
                            const std::array<int, 3>& size, Stop&& stop, Settle&& settle,
                            IsGoal&& is_goal, Step&& step) {
  while (!open.empty()) {
    if (stop()) return {GridSearchEnd::Stopped};
    const GridEntry e = open.top();
    open.pop();
    GridNode& node = table.at(e.key);
    if (node.closed || !settle(e, node)) continue;
    node.closed = true;
    node.parent = e.parent;
    if (is_goal(e)) return {GridSearchEnd::Goal, e.key};
    const GridCell c = gridCell(e.key);
    const std::uint32_t blocked = node.edge_blocked;  // `node` moves when the table grows
    for (int d = 0; d < 26; ++d) {
      if (blocked & (1u << d)) continue;
      const GridCell n = gridNeighbour(c, d);
      if (!insideGrid(n, size)) continue;
      const std::uint64_t key = gridKey(n);
      GridNode& next = table.at(key);
      if (next.closed || next.state == 2) continue;
      const std::optional<GridStep> way = step(c, d, n, e.g, next.g);
      if (!way) continue;
      next.g = std::min(next.g, way->g);
      open.push({way->f, way->g, key, e.key});
    }
  }
  return {GridSearchEnd::Exhausted};
}

/// The cells from the search's first one to `last` by their parents.
std::vector<std::uint64_t> gridPathTo(GridCellTable& table, std::uint64_t last);

}  // namespace handey
