#pragma once
// Reading the JSON files the commands write (sidecars, plan.json, mixtures)
// back: a regular file of bounded size holding one JSON object.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string_view>

namespace caustic {

// Throws InputError naming the file for a missing or non-regular file
// (user_files.h), invalid JSON, or JSON that is not an object (an array, a
// number, ...), so that reading its keys cannot fail as a type error.
nlohmann::json readJsonObjectFile(const std::filesystem::path& path, std::string_view what);

}  // namespace caustic
