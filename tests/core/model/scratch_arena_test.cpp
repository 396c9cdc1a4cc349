#include "core/model/scratch_arena.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace lanecast::core {
namespace {

TEST(ScratchArena, AllocationsAreAlignedDistinctAndItsOwn) {
  ScratchArena arena;
  std::vector<char*> got;
  for (const std::size_t bytes : {1UL, 3UL, 16UL, 17UL, 1000UL, 70000UL}) {
    auto* p = static_cast<char*>(arena.allocate(bytes));
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % alignof(std::max_align_t), 0U) << bytes;
    EXPECT_TRUE(arena.owns(p) && arena.owns(p + bytes - 1)) << bytes;
    for (std::size_t i = 0; i < bytes; ++i) p[i] = static_cast<char>(i);  // writable, all of it
    for (char* q : got) EXPECT_NE(p, q);
    got.push_back(p);
  }
  int on_the_stack = 0;
  EXPECT_FALSE(arena.owns(&on_the_stack));
}

TEST(ScratchArena, ALargeRequestGetsABlockOfItsOwnAndTheArenaGrows) {
  ScratchArena arena;
  arena.allocate(100);
  const std::size_t first = arena.bytes_mapped();
  EXPECT_GT(first, 0U);
  const std::size_t large = 3 * first + 5;
  auto* p = static_cast<char*>(arena.allocate(large));
  EXPECT_GE(arena.bytes_mapped(), first + large);
  EXPECT_TRUE(arena.owns(p + large - 1));
  p[large - 1] = 1;
}

TEST(ScratchArena, TheExpectedSizeIsMappedAsOneBlock) {
  const std::size_t expected = std::size_t{3} << 20;
  ScratchArena arena(expected);
  arena.allocate(100);
  const std::size_t mapped = arena.bytes_mapped();
  EXPECT_GE(mapped, expected);
  arena.allocate(expected - 4096);
  EXPECT_EQ(arena.bytes_mapped(), mapped);
}

TEST(ScratchArena, ArenasNestAndTheOuterIsCurrentAgainAfterward) {
  EXPECT_EQ(ScratchArena::current(), nullptr);
  {
    ScratchArena outer;
    EXPECT_EQ(ScratchArena::current(), &outer);
    {
      ScratchArena inner;
      EXPECT_EQ(ScratchArena::current(), &inner);
      ScratchString s(200, 'x');  // past the small-string buffer: allocated, in the inner arena
      EXPECT_TRUE(inner.owns(s.data()));
      EXPECT_FALSE(outer.owns(s.data()));
    }
    EXPECT_EQ(ScratchArena::current(), &outer);
  }
  EXPECT_EQ(ScratchArena::current(), nullptr);
}

TEST(ScratchArena, AllocatingWithNoArenaIsAnError) {
  ASSERT_EQ(ScratchArena::current(), nullptr);
  EXPECT_THROW(ScratchAllocator<int>().allocate(4), std::logic_error);
}

TEST(ScratchArena, ATreeParsedInItLivesThereAndReadsBackLikeTheText) {
  ScratchArena arena;
  const std::string text =
      R"({"name": "a model whose name is longer than a small string", "rows": [[1, 2.5], [-3e2]],)"
      R"( "ok": true, "none": null})";
  const ScratchJson& tree = arena.make<ScratchJson>(ScratchJson::parse(text));
  EXPECT_TRUE(arena.owns(&tree));
  EXPECT_EQ(tree.at("rows").at(1).at(0).get<double>(), -300.0);
  EXPECT_EQ(tree.at("rows").at(0).size(), 2U);
  const ScratchString& name = tree.at("name").get_ref<const ScratchString&>();
  EXPECT_TRUE(arena.owns(name.data()));
  EXPECT_TRUE(arena.owns(&tree.at("rows").at(0).at(1)));  // array storage too
  EXPECT_EQ(nlohmann::json::parse(tree.dump()), nlohmann::json::parse(text));
}

class ReadFileInto : public ::testing::Test {
 protected:
  std::filesystem::path path_ = std::filesystem::temp_directory_path() /
                                ("lanecast_scratch_" + std::to_string(::getpid()) + ".bin");
  void write(const std::string& bytes) const { std::ofstream(path_, std::ios::binary) << bytes; }
  void TearDown() override { std::filesystem::remove(path_); }
};

TEST_F(ReadFileInto, ReadsTheWholeFileIntoTheArena) {
  std::string bytes(3 << 20, '\0');  // larger than the arena's first block
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 7 % 251);
  write(bytes);
  ScratchArena arena;
  Result<std::string_view> got = read_file_into(arena, path_);
  ASSERT_TRUE(got) << got.status().message();
  EXPECT_EQ(*got, bytes);
  EXPECT_TRUE(arena.owns(got->data()));
}

TEST_F(ReadFileInto, AnEmptyFileIsAnEmptyView) {
  write("");
  ScratchArena arena;
  Result<std::string_view> got = read_file_into(arena, path_);
  ASSERT_TRUE(got) << got.status().message();
  EXPECT_TRUE(got->empty());
}

TEST_F(ReadFileInto, AMissingFileIsAnErrorThatNamesIt) {
  ScratchArena arena;
  Result<std::string_view> got = read_file_into(arena, path_);
  ASSERT_FALSE(got);
  EXPECT_NE(got.status().message().find(path_.string()), std::string::npos);
  EXPECT_NE(got.status().message().find("cannot open"), std::string::npos);
}

TEST_F(ReadFileInto, ADirectoryIsAnError) {
  ScratchArena arena;
  EXPECT_FALSE(read_file_into(arena, std::filesystem::temp_directory_path()));
}

}  // namespace
}  // namespace lanecast::core
