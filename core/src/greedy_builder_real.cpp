#include "greedy_builder.hpp"

namespace formation::core::detail {

template std::optional<std::pair<cvector, std::vector<int>>> build<double>(const cmatrix&, int,
                                                                           const interrupt&,
                                                                           std::string&);

}  // namespace formation::core::detail
