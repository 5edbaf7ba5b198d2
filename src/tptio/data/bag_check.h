#pragma once
// Structural check of a ROS1 bag file before rosbag_storage reads it.
//
// rosbag_storage trusts the lengths and positions stored in the file: a corrupt or truncated bag
// can make it allocate gigabytes (a record or chunk length of 2^32), read past a buffer, or
// dereference a connection that does not exist; ROS deserialization resizes a message's vectors
// and strings to the length found in the data before checking it. Found by fuzzing
// (fuzz/fuzz_rosbag.cpp). This check walks the whole file first and throws InputError
// "BAG: not a readable ROS1 bag: byte N: what is wrong" instead:
//  * the "#ROSBAG V2.0" line (format 2.0 only: 1.2 predates ROS Diamondback), no encryption;
//  * every top-level record (header length, well-formed "name=value" fields, data length) lies
//    inside the file and the records end exactly at the end of the file (truncated otherwise);
//  * the file header's index_pos, connection and chunk counts point at the connection and chunk
//    info records; each chunk info points at a chunk record, followed by its index records;
//  * each chunk decompresses (none, lz4, bz2; at most 1 GiB) to its stated size, its records lie
//    inside it, and each index entry names a known connection and a message record in the chunk.
// Cost: one pass over the file (compressed chunks are decompressed once more than by the reader).
//
// Messages are checked one at a time when they are decoded (messageLengthProblem), so that one
// bad message (e.g. another type filed under an image topic) costs that message, not the bag.
#include <cstddef>
#include <cstdint>
#include <string>

namespace tptio {

/// Throws InputError when `path` is not a well-formed ROS bag 2.0 file (see above). Also
/// throws when the build has no ROS bag support.
void checkBagStructure(const std::string& path);

/// For the message types tptio deserializes (sensor_msgs/Image, CompressedImage, Imu, when the md5
/// is the one of the sensor_msgs this build uses): "" when every string/array length of the
/// serialized message `data` lies inside it, else what is wrong. Other types: "".
std::string messageLengthProblem(const std::string& datatype, const std::string& md5, const std::uint8_t* data,
                                 std::size_t size);

}  // namespace tptio
