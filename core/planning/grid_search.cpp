#include "core/planning/grid_search.hpp"

namespace handey {

GridNode& GridCellTable::at(std::uint64_t key) {
  GridNode* n = &probe(key);
  if (n->used) return *n;
  if (4 * (count_ + 1) > 3 * slots_.size()) {
    grow();
    n = &probe(key);
  }
  n->used = true;
  n->key = key;
  ++count_;
  return *n;
}

void GridCellTable::resetSearch() {
  for (GridNode& n : slots_) {
    n.g = std::numeric_limits<double>::infinity();
    n.closed = false;
    n.parent = 0;
  }
}

GridNode& GridCellTable::probe(std::uint64_t key) {
  const size_t mask = slots_.size() - 1;
  // splitmix64's finaliser: every bit of the key (three packed indices) reaches the slot.
  std::uint64_t h = key;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  h ^= h >> 31;
  size_t i = static_cast<size_t>(h) & mask;
  while (slots_[i].used && slots_[i].key != key) i = (i + 1) & mask;
  return slots_[i];
}

void GridCellTable::grow() {
  std::vector<GridNode> old(slots_.size() * 2);
  old.swap(slots_);
  for (const GridNode& n : old) {
    if (n.used) probe(n.key) = n;
  }
}

std::vector<std::uint64_t> gridPathTo(GridCellTable& table, std::uint64_t last) {
  std::vector<std::uint64_t> cells;
  for (std::uint64_t k = last; k != kNoGridParent; k = table.at(k).parent) cells.push_back(k);
  std::reverse(cells.begin(), cells.end());
  return cells;
}

}  // namespace handey
