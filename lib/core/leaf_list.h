#pragma once
/// \file leaf_list.h
/// The leaves of a tree as a vector, for parallel loops over leaves.
#include <vector>

namespace myomesh {

/// Leaves of a tree in the tree's own (deterministic) order. Two trees with the same
/// topology list their leaves in the same order, so index i names the same leaf in both.
template <typename TreeT>
std::vector<const typename TreeT::LeafNodeType*> constLeaves(const TreeT& tree)
{
    std::vector<const typename TreeT::LeafNodeType*> leaves;
    leaves.reserve(tree.leafCount());
    for (auto it = tree.cbeginLeaf(); it; ++it) leaves.push_back(&*it);
    return leaves;
}

/// The same, for writing into the leaves.
template <typename TreeT>
std::vector<typename TreeT::LeafNodeType*> mutableLeaves(TreeT& tree)
{
    std::vector<typename TreeT::LeafNodeType*> leaves;
    leaves.reserve(tree.leafCount());
    for (auto it = tree.beginLeaf(); it; ++it) leaves.push_back(&*it);
    return leaves;
}

} // namespace myomesh
