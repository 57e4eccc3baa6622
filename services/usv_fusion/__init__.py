"""The USV fusion: two USV LiDAR views -> one set of obstacles (MGNN-DANet matching, pose correction, clustering)."""
