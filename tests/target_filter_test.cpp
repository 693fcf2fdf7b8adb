#include <gtest/gtest.h>
int placeholder_filter_test;
