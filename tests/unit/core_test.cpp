#include <gtest/gtest.h>
#include "core/sampling.h"
TEST(Placeholder, Builds) { EXPECT_EQ(lr::concentric_sample_disk({0.5,0.5}).x, 0); }
