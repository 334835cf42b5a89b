#include "greedy_builder.hpp"

namespace formation::core::detail {

template std::optional<std::pair<cvector, std::vector<int>>> build<complex>(const cmatrix&, int,
                                                                            const interrupt&,
                                                                            std::string&);

}  // namespace formation::core::detail
